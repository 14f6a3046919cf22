//! Function names the generated code can use: identifiers that are no keyword, no name the
//! generated code already uses, and no name its standard library declares, per language.

use crate::error::Error;

/// The languages [`super::c`], [`super::rust`] and [`super::structured_text`] write.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Language {
    /// C99 (and later standards' keywords).
    C,
    /// Rust (2024 edition keywords).
    Rust,
    /// IEC 61131-3 Structured Text (case-insensitive).
    StructuredText,
}

impl Language {
    /// The language's name in prose.
    pub fn name(self) -> &'static str {
        match self {
            Language::C => "C",
            Language::Rust => "Rust",
            Language::StructuredText => "Structured Text",
        }
    }
}

/// The longest function name accepted: C99 guarantees 63 significant characters in an
/// internal identifier.
pub const MAX_NAME_CHARS: usize = 63;

/// C99/C11/C23 keywords, and `main`.
const C_KEYWORDS: &[&str] = &[
    "auto",
    "break",
    "case",
    "char",
    "const",
    "continue",
    "default",
    "do",
    "double",
    "else",
    "enum",
    "extern",
    "float",
    "for",
    "goto",
    "if",
    "inline",
    "int",
    "long",
    "register",
    "restrict",
    "return",
    "short",
    "signed",
    "sizeof",
    "static",
    "struct",
    "switch",
    "typedef",
    "union",
    "unsigned",
    "void",
    "volatile",
    "while",
    "alignas",
    "alignof",
    "bool",
    "constexpr",
    "false",
    "nullptr",
    "static_assert",
    "thread_local",
    "true",
    "typeof",
    "typeof_unqual",
    "main",
];

/// Every function and function-like macro `<math.h>` declares (C99 7.12): the generated file
/// includes it, so a function of such a name clashes with its declaration, and a macro
/// rewrites it. Their `f` and `l` variants (`sqrtf`, `sqrtl`) are matched by [`c_reserved`].
const C_MATH: &[&str] = &[
    "acos",
    "asin",
    "atan",
    "atan2",
    "cos",
    "sin",
    "tan",
    "acosh",
    "asinh",
    "atanh",
    "cosh",
    "sinh",
    "tanh",
    "exp",
    "exp2",
    "expm1",
    "frexp",
    "ilogb",
    "ldexp",
    "log",
    "log10",
    "log1p",
    "log2",
    "logb",
    "modf",
    "scalbn",
    "scalbln",
    "cbrt",
    "fabs",
    "hypot",
    "pow",
    "sqrt",
    "erf",
    "erfc",
    "lgamma",
    "tgamma",
    "ceil",
    "floor",
    "nearbyint",
    "rint",
    "lrint",
    "llrint",
    "round",
    "lround",
    "llround",
    "trunc",
    "fmod",
    "remainder",
    "remquo",
    "copysign",
    "nan",
    "nextafter",
    "nexttoward",
    "fdim",
    "fmax",
    "fmin",
    "fma",
    "fpclassify",
    "isfinite",
    "isinf",
    "isnan",
    "isnormal",
    "signbit",
    "isgreater",
    "isgreaterequal",
    "isless",
    "islessequal",
    "islessgreater",
    "isunordered",
];

/// `<math.h>` object-like macros: upper case, compared exactly.
const C_MATH_MACROS: &[&str] = &[
    "HUGE_VAL",
    "HUGE_VALF",
    "HUGE_VALL",
    "INFINITY",
    "NAN",
    "FP_INFINITE",
    "FP_NAN",
    "FP_NORMAL",
    "FP_SUBNORMAL",
    "FP_ZERO",
    "FP_FAST_FMA",
    "FP_FAST_FMAF",
    "FP_FAST_FMAL",
    "FP_ILOGB0",
    "FP_ILOGBNAN",
    "MATH_ERRNO",
    "MATH_ERREXCEPT",
    "math_errhandling",
];

/// Rust's strict and reserved keywords (2024 edition).
const RUST_RESERVED: &[&str] = &[
    "as", "break", "const", "continue", "crate", "else", "enum", "extern", "false", "fn", "for",
    "if", "impl", "in", "let", "loop", "match", "mod", "move", "mut", "pub", "ref", "return",
    "self", "Self", "static", "struct", "super", "trait", "true", "type", "unsafe", "use", "where",
    "while", "async", "await", "dyn", "abstract", "become", "box", "do", "final", "macro",
    "override", "priv", "typeof", "unsized", "virtual", "yield", "try", "gen",
];

/// IEC 61131-3 keywords, elementary type names and the standard functions the generated
/// block calls (Structured Text is case-insensitive: compared in upper case).
const ST_RESERVED: &[&str] = &[
    "ACTION",
    "END_ACTION",
    "AND",
    "ARRAY",
    "AT",
    "BOOL",
    "BY",
    "BYTE",
    "CASE",
    "END_CASE",
    "CONFIGURATION",
    "END_CONFIGURATION",
    "CONSTANT",
    "DATE",
    "DINT",
    "DO",
    "DT",
    "DWORD",
    "ELSE",
    "ELSIF",
    "EN",
    "ENO",
    "EXIT",
    "FALSE",
    "FOR",
    "END_FOR",
    "FUNCTION",
    "END_FUNCTION",
    "FUNCTION_BLOCK",
    "END_FUNCTION_BLOCK",
    "IF",
    "END_IF",
    "INT",
    "LINT",
    "LREAL",
    "LWORD",
    "MOD",
    "NOT",
    "OF",
    "OR",
    "PROGRAM",
    "END_PROGRAM",
    "REAL",
    "REPEAT",
    "END_REPEAT",
    "RETAIN",
    "RETURN",
    "SINT",
    "STEP",
    "END_STEP",
    "STRING",
    "STRUCT",
    "END_STRUCT",
    "THEN",
    "TIME",
    "TO",
    "TYPE",
    "END_TYPE",
    "UDINT",
    "UINT",
    "ULINT",
    "UNTIL",
    "USINT",
    "VAR",
    "END_VAR",
    "VAR_INPUT",
    "VAR_OUTPUT",
    "VAR_IN_OUT",
    "VAR_TEMP",
    "VAR_GLOBAL",
    "VAR_EXTERNAL",
    "WHILE",
    "END_WHILE",
    "WORD",
    "WSTRING",
    "XOR",
    "TRUE",
    "ABS",
    "SQRT",
    "LN",
    "LOG",
    "EXP",
    "SIN",
    "COS",
    "TAN",
    "MIN",
    "MAX",
    "TOD",
];

/// Whether `name` is a C keyword, `main`, or a name `<math.h>` declares (with its `f` and
/// `l` variants: `sqrtf`, `sqrtl`).
fn c_reserved(name: &str) -> bool {
    C_KEYWORDS.contains(&name)
        || C_MATH.contains(&name)
        || C_MATH_MACROS.contains(&name)
        || name
            .strip_suffix(['f', 'l'])
            .is_some_and(|base| C_MATH.contains(&base))
}

/// Whether `name` is reserved in `language` (a keyword, or a name the generated code or its
/// standard library already uses).
pub fn is_reserved(name: &str, language: Language) -> bool {
    match language {
        Language::C => c_reserved(name),
        Language::Rust => RUST_RESERVED.contains(&name),
        Language::StructuredText => ST_RESERVED.contains(&name.to_ascii_uppercase().as_str()),
    }
}

/// Checks a function name for the code generated in `language`: an ASCII identifier (a
/// letter, then letters, digits and `_`) of at most [`MAX_NAME_CHARS`] characters that is not
/// reserved in the language ([`is_reserved`]). The generators ([`super::c`], [`super::rust`],
/// [`super::structured_text`]) run it on every name; the command lines run it before loading
/// a model.
///
/// # Errors
/// [`Error::Export`] saying what is wrong; it quotes at most [`MAX_NAME_CHARS`]
/// characters of `name`.
///
/// # Examples
/// ```
/// use narx::export::{Language, check_function_name};
/// assert!(check_function_name("crane_sway", Language::Rust).is_ok());
/// let e = check_function_name("fn", Language::Rust).unwrap_err().to_string();
/// assert!(e.contains("`fn` is a reserved word in Rust"), "{e}");
/// assert!(check_function_name("fn", Language::C).is_ok());
/// assert!(check_function_name("End_If", Language::StructuredText).is_err());
/// assert!(check_function_name("1x", Language::C).is_err());
/// ```
pub fn check_function_name(name: &str, language: Language) -> Result<(), Error> {
    let fail = |reason: String| Err(Error::Export { reason });
    let identifier = name.starts_with(|c: char| c.is_ascii_alphabetic())
        && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
    if !identifier {
        let mut shown: String = name.chars().take(MAX_NAME_CHARS).collect();
        if name.chars().nth(MAX_NAME_CHARS).is_some() {
            shown.push('…');
        }
        return fail(format!(
            "function name `{shown}` is not an identifier; expected an identifier (an ASCII \
             letter, then letters, digits and `_`)"
        ));
    }
    if name.len() > MAX_NAME_CHARS {
        return fail(format!(
            "function name: {} characters, expected at most {MAX_NAME_CHARS}",
            name.len()
        ));
    }
    if is_reserved(name, language) {
        return fail(format!(
            "function name `{name}` is a reserved word in {}; the generated code would not \
             compile",
            language.name()
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    const LANGUAGES: [Language; 3] = [Language::C, Language::Rust, Language::StructuredText];

    #[test]
    fn function_names() {
        for (name, language, ok) in [
            ("crane_sway", Language::C, true),
            ("fn", Language::Rust, false),
            ("fn", Language::C, true),
            ("fn", Language::StructuredText, true),
            ("double", Language::C, false),
            ("sqrt", Language::C, false),
            ("sqrtf", Language::C, false),
            ("fminl", Language::C, false),
            ("isnan", Language::C, false),
            ("INFINITY", Language::C, false),
            ("Infinity", Language::C, true),
            ("self_", Language::Rust, true),
            ("pow", Language::C, false),
            ("powder", Language::C, true),
            ("half", Language::C, true),
            ("Self", Language::Rust, false),
            ("end_if", Language::StructuredText, false),
            ("Sway", Language::StructuredText, true),
            ("1x", Language::C, false),
            ("_x", Language::Rust, false),
            ("a-b", Language::Rust, false),
            ("é", Language::Rust, false),
            ("", Language::C, false),
        ] {
            assert_eq!(
                check_function_name(name, language).is_ok(),
                ok,
                "{name} in {}",
                language.name()
            );
        }
        let long = "a".repeat(MAX_NAME_CHARS + 1);
        let e = check_function_name(&long, Language::C)
            .unwrap_err()
            .to_string();
        assert!(e.contains("64 characters, expected at most 63"), "{e}");
        assert!(check_function_name(&long[1..], Language::C).is_ok());
        let e = check_function_name("1x", Language::C)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("`1x` is not an identifier; expected an identifier"),
            "{e}"
        );
    }

    proptest::proptest! {
        /// Any text: no panic, and an accepted name is a short ASCII identifier that is no
        /// reserved word; the error quotes at most `MAX_NAME_CHARS` characters of it.
        #[test]
        fn accepted_names_are_identifiers(name in "\\PC{0,100}") {
            for language in LANGUAGES {
                match check_function_name(&name, language) {
                    Ok(()) => {
                        proptest::prop_assert!(name.len() <= MAX_NAME_CHARS);
                        proptest::prop_assert!(name.starts_with(|c: char| c.is_ascii_alphabetic()));
                        proptest::prop_assert!(
                            name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
                        );
                        proptest::prop_assert!(!is_reserved(&name, language));
                    }
                    Err(e) => proptest::prop_assert!(e.to_string().len() < 64 * 4 + 160),
                }
            }
        }

        /// Every identifier of the allowed length is accepted exactly when it is not reserved
        /// (the generator hits the short keywords often).
        #[test]
        fn identifiers_are_accepted_unless_reserved(
            name in "[a-zA-Z][a-zA-Z0-9_]{0,62}|fn|double|sqrt|sqrtf|end_if|Self|VAR|NAN",
        ) {
            for language in LANGUAGES {
                proptest::prop_assert_eq!(
                    check_function_name(&name, language).is_ok(),
                    !is_reserved(&name, language)
                );
            }
        }
    }
}
