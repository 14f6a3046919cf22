//! The front table both command lines' `fit` print: one member per row, the chosen one
//! marked `*`, fitting a terminal of [`TABLE_WIDTH`] columns by default (numbers to 3
//! significant digits, equations cut with `…`) or everything in full (`--wide`); colour only
//! on a terminal and never with a non-empty `NO_COLOR`.

use std::fmt::Write as _;

use crate::export::{self, Exportable};

/// The width the default front table fits: a terminal of 100 columns.
pub const TABLE_WIDTH: usize = 100;

/// The width of the [`Column::origins`] column: its longest name, `evolved`.
const ORIGIN_WIDTH: usize = 7;

/// When `fit` colours its front table (`--color`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum ColorChoice {
    /// When standard output is a terminal and `NO_COLOR` is unset or empty.
    #[default]
    Auto,
    /// Always (also into a file or a pipe, and whatever `NO_COLOR` says).
    Always,
    /// Never.
    Never,
}

impl ColorChoice {
    /// Whether to colour: `always` / `never`, else only onto a terminal and only when
    /// `NO_COLOR` is unset or empty (<https://no-color.org>: any non-empty value turns
    /// colour off).
    ///
    /// # Examples
    /// ```
    /// use narx::cli::ColorChoice;
    /// assert!(ColorChoice::Auto.colour(true, None));
    /// assert!(!ColorChoice::Auto.colour(true, Some("1".into())));
    /// assert!(ColorChoice::Always.colour(false, Some("1".into())));
    /// ```
    pub fn colour(self, terminal: bool, no_color: Option<std::ffi::OsString>) -> bool {
        match self {
            ColorChoice::Always => true,
            ColorChoice::Never => false,
            ColorChoice::Auto => terminal && no_color.is_none_or(|v| v.is_empty()),
        }
    }

    /// [`ColorChoice::colour`] for standard output and the process's `NO_COLOR`.
    pub fn for_stdout(self) -> bool {
        use std::io::IsTerminal as _;
        self.colour(
            std::io::stdout().is_terminal(),
            std::env::var_os("NO_COLOR"),
        )
    }
}

/// How `fit` prints its front tables.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct TableStyle {
    /// Every column, 5 significant digits, whole equations.
    pub wide: bool,
    /// ANSI colours: the header bold, the chosen row green.
    pub colour: bool,
}

/// One column of a front table: its header and one cell per member, right-aligned to
/// `width` characters.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Column {
    /// The header.
    pub header: String,
    /// The width the cells are right-aligned to (a longer cell widens its row).
    pub width: usize,
    /// One cell per member, in row order.
    pub cells: Vec<String>,
}

impl Column {
    /// A column of `width` characters of whole numbers.
    pub fn integers(header: &str, width: usize, values: impl IntoIterator<Item = usize>) -> Column {
        Column {
            header: header.to_string(),
            width,
            cells: values.into_iter().map(|v| v.to_string()).collect(),
        }
    }

    /// A column of `width` characters of each member's origin
    /// ([`mggp::narx::identify::Origin::name`]: `evolved`, `frols`, `hybrid`), headed
    /// `origin`, so a front table says which model is the evolution's.
    ///
    /// # Examples
    /// ```
    /// use mggp::narx::identify::Origin;
    /// use narx::cli::Column;
    /// let c = Column::origins([Origin::Evolved, Origin::Frols]);
    /// assert_eq!((c.header.as_str(), c.cells.as_slice()), ("origin", &["evolved".to_string(),
    ///            "frols".to_string()][..]));
    /// ```
    pub fn origins(values: impl IntoIterator<Item = mggp::narx::identify::Origin>) -> Column {
        Column {
            header: "origin".to_string(),
            width: ORIGIN_WIDTH,
            cells: values.into_iter().map(|o| o.name().to_string()).collect(),
        }
    }

    /// A column of `width` characters whose cells are `values` in exponent form with
    /// `digits` significant digits, `-` where a value is missing.
    ///
    /// # Examples
    /// ```
    /// use narx::cli::Column;
    /// let c = Column::numbers("MSE", 10, 3, [Some(0.000123456), None]);
    /// assert_eq!(c.cells, ["1.23e-4", "-"]);
    /// ```
    pub fn numbers(
        header: &str,
        width: usize,
        digits: usize,
        values: impl IntoIterator<Item = Option<f64>>,
    ) -> Column {
        let decimals = digits.saturating_sub(1);
        Column {
            header: header.to_string(),
            width,
            cells: values
                .into_iter()
                .map(|v| v.map_or("-".to_string(), |v| format!("{v:.decimals$e}")))
                .collect(),
        }
    }
}

/// The table of a front: the header, then one row per member (`*` marks `chosen`) with its
/// index, its cells and its equation. With `style.wide` every equation is whole; otherwise
/// each is cut (with `…`) to what is left of [`TABLE_WIDTH`]. `equations` hold one per
/// member, as the row should show them ([`short_equation`] by default, [`export::text`]
/// wide).
pub fn front_table(
    columns: &[Column],
    equations: &[String],
    chosen: usize,
    style: TableStyle,
) -> String {
    let (bold, green, reset) = if style.colour {
        ("\x1b[1m", "\x1b[32m", "\x1b[0m")
    } else {
        ("", "", "")
    };
    let mut header = String::from("   #");
    for c in columns {
        let _ = write!(header, " {:>w$}", c.header, w = c.width);
    }
    let mut s = format!("{bold}{header}  equation{reset}\n");
    for (i, equation) in equations.iter().enumerate() {
        let (mark, on, off) = if i == chosen {
            ('*', green, reset)
        } else {
            (' ', "", "")
        };
        let mut row = format!("{mark}{i:>3}");
        for c in columns {
            let cell = c.cells.get(i).map_or("", String::as_str);
            let _ = write!(row, " {cell:>w$}", w = c.width);
        }
        let equation = if style.wide {
            equation.clone()
        } else {
            // What is left of the width (less if a cell outgrew its column).
            cut(
                equation,
                TABLE_WIDTH.saturating_sub(row.chars().count() + 2),
            )
        };
        let _ = writeln!(s, "{on}{row}  {equation}{off}");
    }
    s
}

/// `text` cut to at most `width` characters, the cut marked with `…`.
///
/// # Examples
/// ```
/// assert_eq!(narx::cli::cut("abcd", 3), "ab…");
/// assert_eq!(narx::cli::cut("ααα", 3), "ααα");
/// ```
pub fn cut(text: &str, width: usize) -> String {
    if text.chars().count() <= width {
        return text.to_string();
    }
    let mut out: String = text.chars().take(width.saturating_sub(1)).collect();
    out.push('…');
    out
}

/// `model` as [`export::text`] writes it, with the weights to 3 significant digits (the
/// default front table's equations: `export --format text` gives them in full).
pub fn short_equation(model: &impl Exportable) -> String {
    let ps = model.primitive_set();
    let mut s = format!("{}(k) = {:.2e}", model.output_symbol(), model.bias());
    for (g, w) in model.genes().iter().zip(model.weights()) {
        let body = gp_core::text::to_infix(g, &ps);
        // A sum or difference needs parentheses after its weight.
        let body = if matches!(
            g.root().symbol(),
            gp_core::Symbol::Add | gp_core::Symbol::Sub
        ) {
            format!("({body})")
        } else {
            body
        };
        let sign = if w.is_sign_negative() { '-' } else { '+' };
        let _ = write!(s, " {sign} {:.2e}*{body}", w.abs());
    }
    s
}

/// The lines `fit` prints for the models it stores, one each: `stored `, then the equation
/// as [`export::text`] writes it (`wide`: what the file holds, weights in full) or, by
/// default, as [`short_equation`] cut to [`TABLE_WIDTH`] columns.
pub fn stored_lines<'m, M: Exportable + 'm>(
    models: impl IntoIterator<Item = &'m M>,
    wide: bool,
) -> String {
    let mut s = String::new();
    for m in models {
        let line = if wide {
            format!("stored {}", export::text(m))
        } else {
            cut(&format!("stored {}", short_equation(m)), TABLE_WIDTH)
        };
        let _ = writeln!(s, "{line}");
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn colour_only_on_a_terminal_without_no_color() {
        use std::ffi::OsString;
        for (choice, terminal, no_color, want) in [
            (ColorChoice::Auto, true, None, true),
            (ColorChoice::Auto, false, None, false),
            (ColorChoice::Auto, true, Some(""), true),
            (ColorChoice::Auto, true, Some("1"), false),
            (ColorChoice::Auto, true, Some("false"), false),
            (ColorChoice::Always, false, Some("1"), true),
            (ColorChoice::Never, true, None, false),
        ] {
            let env = no_color.map(OsString::from);
            assert_eq!(
                choice.colour(terminal, env),
                want,
                "{terminal} {no_color:?}"
            );
        }
    }

    #[test]
    fn cut_marks_the_cut_and_counts_characters() {
        assert_eq!(cut("abc", 3), "abc");
        assert_eq!(cut("abcd", 3), "ab…");
        assert_eq!(cut("ααα", 3), "ααα");
        assert_eq!(cut("αααα", 2), "α…");
    }

    #[test]
    fn rows_align_under_the_header_and_fit_the_width() {
        let columns = [
            Column::integers("cplx", 5, [3, 12]),
            Column::numbers("MSE", 10, 3, [Some(1.5e-3), None]),
        ];
        let eqs = ["y(k) = 1".to_string(), "y".repeat(500)];
        let t = front_table(&columns, &eqs, 1, TableStyle::default());
        let lines: Vec<&str> = t.lines().collect();
        assert_eq!(lines[0], "   #  cplx        MSE  equation");
        assert_eq!(lines[1], "   0     3    1.50e-3  y(k) = 1");
        assert!(
            lines[2].starts_with("*  1    12          -  yyy"),
            "{}",
            lines[2]
        );
        assert_eq!(lines[2].chars().count(), TABLE_WIDTH);
        let wide = front_table(
            &columns,
            &eqs,
            1,
            TableStyle {
                wide: true,
                colour: false,
            },
        );
        assert!(wide.lines().nth(2).unwrap().ends_with(&eqs[1]));
    }
}
