//! Export tests: the generated C and Rust are compiled with the system tools, run on sample
//! inputs, and must reproduce the library's one-step predictions; LaTeX/ST are snapshots.

use std::fmt::Write as _;
use std::path::Path;
use std::process::Command;

use crane_predictor::{CraneModel, Output, RealtimePredictor, RunConstants, export};
use gp_core::Symbol;

use crate::common::{naive_predict, paper_eq15, paper_eq16, random_model, random_rows};

const PAPER_FUNCTIONS: [Symbol; 4] = [Symbol::Add, Symbol::Sub, Symbol::Mul, Symbol::Aq];

/// Models under test: the paper's two equations, random models over the paper's functions
/// (whose results must be bit-identical: + − × / sqrt are correctly rounded in IEEE 754)
/// and random models over every function (libm's sin/cos/tanh/exp/log, shared by C and Rust
/// on this platform).
fn models() -> Vec<(CraneModel, bool)> {
    let mut v = vec![(paper_eq15(), true), (paper_eq16(), true)];
    for seed in 0..6 {
        let out = if seed % 2 == 0 {
            Output::Position
        } else {
            Output::Sway
        };
        v.push((random_model(seed, out, &PAPER_FUNCTIONS), true));
    }
    for seed in 100..106 {
        v.push((random_model(seed, Output::Sway, &Symbol::FUNCTIONS), false));
    }
    v
}

/// The library's one-step predictions (`mggp::Model::predict` on terminal columns), checked
/// against the real-time predictor's compiled code and an independent naive evaluator.
fn library_predictions(model: &CraneModel, rows: &[Vec<f64>]) -> Vec<f64> {
    let columns: Vec<Vec<f64>> = (0..model.terminals().len())
        .map(|j| rows.iter().map(|r| r[j]).collect())
        .collect();
    let refs: Vec<&[f64]> = columns.iter().map(Vec::as_slice).collect();
    let lib = model.model().predict(&refs);
    let c = RunConstants {
        mass: 10.0,
        gravity: 9.81,
        rope_length: 1.0,
        sample_time: 0.1,
    };
    let mut p = RealtimePredictor::new(&[model], 1, c).unwrap();
    for (r, y) in rows.iter().zip(&lib) {
        assert_eq!(y.to_bits(), p.one_step(0, r).to_bits());
        assert_eq!(y.to_bits(), naive_predict(model, r).to_bits());
    }
    lib
}

fn rows_literal(rows: &[Vec<f64>], open: &str, close: &str) -> String {
    let mut s = String::new();
    for r in rows {
        let vals: Vec<String> = r.iter().map(|x| format!("{x:e}")).collect();
        let _ = writeln!(s, "    {open}{}{close},", vals.join(", "));
    }
    s
}

fn run(cmd: &mut Command) -> String {
    let out = cmd.output().expect("the tool runs");
    assert!(
        out.status.success(),
        "{cmd:?} failed:\n{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

fn check_outputs(stdout: &str, expected: &[Vec<f64>], exact: &[bool], lang: &str) {
    let lines: Vec<&str> = stdout.lines().collect();
    let n_rows = expected[0].len();
    assert_eq!(lines.len(), expected.len() * n_rows, "{lang}: output lines");
    for (m, (want, &exact)) in expected.iter().zip(exact).enumerate() {
        for (r, w) in want.iter().enumerate() {
            let got: f64 = lines[m * n_rows + r].trim().parse().unwrap();
            if exact {
                assert_eq!(
                    got.to_bits(),
                    w.to_bits(),
                    "{lang} model {m} row {r}: {got} vs {w}"
                );
            } else {
                let rel = (got - w).abs() / w.abs().max(1e-300);
                assert!(
                    rel <= 1e-12 || got.to_bits() == w.to_bits(),
                    "{lang} model {m} row {r}: {got} vs {w}"
                );
            }
        }
    }
}

fn write(dir: &Path, name: &str, text: &str) -> std::path::PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// Compiles C source as the exported code is meant to be (C99, no FMA contraction, warnings
/// as errors), runs it and returns its output.
fn compile_and_run_c(dir: &Path, name: &str, src: &str) -> String {
    let file = write(dir, &format!("{name}.c"), src);
    let exe = dir.join(name);
    run(Command::new("cc")
        .args([
            "-std=c99",
            "-O2",
            "-ffp-contract=off",
            "-Wall",
            "-Werror",
            "-o",
        ])
        .arg(&exe)
        .arg(&file)
        .arg("-lm"));
    run(&mut Command::new(&exe))
}

#[test]
fn c_export_compiles_and_matches_the_library() {
    let dir = tempfile::tempdir().unwrap();
    let models = models();
    let mut src = String::from("#include <stdio.h>\n");
    let mut main = String::from("int main(void) {\n");
    let mut expected = Vec::new();
    for (i, (m, _)) in models.iter().enumerate() {
        let name = format!("model{i}");
        src.push_str(&export::c(m, &name).unwrap());
        let rows = random_rows(i as u64, 20, m.terminals().len());
        let _ = writeln!(
            src,
            "static const double rows{i}[{}][{}] = {{\n{}}};",
            rows.len(),
            m.terminals().len(),
            rows_literal(&rows, "{", "}")
        );
        let _ = writeln!(
            main,
            "    for (int r = 0; r < {}; ++r) printf(\"%.17g\\n\", {name}(rows{i}[r]));",
            rows.len()
        );
        expected.push(library_predictions(m, &rows));
    }
    main.push_str("    return 0;\n}\n");
    src.push_str(&main);
    let out = compile_and_run_c(dir.path(), "models", &src);
    let exact: Vec<bool> = models.iter().map(|(_, e)| *e).collect();
    check_outputs(&out, &expected, &exact, "C");
}

#[test]
fn rust_export_compiles_and_matches_the_library() {
    let dir = tempfile::tempdir().unwrap();
    let models = models();
    let mut src = String::from("#![deny(warnings)]\n");
    let mut main = String::from("fn main() {\n");
    let mut expected = Vec::new();
    for (i, (m, _)) in models.iter().enumerate() {
        let name = format!("model{i}");
        src.push_str(&export::rust(m, &name).unwrap());
        let rows = random_rows(i as u64, 20, m.terminals().len());
        let _ = writeln!(
            src,
            "const ROWS{i}: [[f64; {}]; {}] = [\n{}];",
            m.terminals().len(),
            rows.len(),
            rows_literal(&rows, "[", "]")
        );
        let _ = writeln!(
            main,
            "    for r in &ROWS{i} {{ println!(\"{{:e}}\", {name}(r)); }}"
        );
        expected.push(library_predictions(m, &rows));
    }
    main.push_str("}\n");
    src.push_str(&main);
    let file = write(dir.path(), "models.rs", &src);
    let exe = dir.path().join("models_rs");
    let rustc = std::env::var("RUSTC").unwrap_or_else(|_| "rustc".into());
    run(Command::new(rustc)
        .args(["--edition", "2021", "-O", "-o"])
        .arg(&exe)
        .arg(&file));
    let out = run(&mut Command::new(&exe));
    // Every model, whatever its functions, must be bit-identical in Rust (same code paths).
    let exact = vec![true; models.len()];
    check_outputs(&out, &expected, &exact, "Rust");
}

#[test]
fn structured_text_snapshot() {
    let st = export::structured_text(&paper_eq15(), "crane_position").unwrap();
    let expected = r#"(* Generated by crane-predictor 0.1.0: one-step model of the position x(k). *)
(* x(k) = bias + sum_i w_i * G_i(terminals); iterate it for k-step-ahead prediction. *)
(* aq(a, b) = a / sqrt(b*b + 1e-4) is the analytic quotient (eq. 10 of the paper). *)
(* Terminals: *)
(*   u_k1 = u(k-1) *)
(*   u_k2 = u(k-2) *)
(*   u_k3 = u(k-3) *)
(*   u_k4 = u(k-4) *)
(*   u_k5 = u(k-5) *)
(*   x_k1 = x(k-1) *)
(*   x_k2 = x(k-2) *)
(*   x_k3 = x(k-3) *)
(*   m = m *)
(*   g = g *)
(*   inv_l = 1/l *)
(*   ts = ts *)

FUNCTION CRANE_POSITION_AQ : LREAL
VAR_INPUT
    a : LREAL;
    b : LREAL;
END_VAR
VAR
    mag : LREAL;
    quot : LREAL;
END_VAR
mag := ABS(b);
IF mag > 1.0E150 THEN
    quot := a / mag;
ELSE
    quot := a / SQRT(b * b + 1.0E-4);
END_IF;
IF quot > 1.7976931348623157E308 THEN
    quot := 1.7976931348623157E308;
ELSIF quot < -1.7976931348623157E308 THEN
    quot := -1.7976931348623157E308;
END_IF;
CRANE_POSITION_AQ := quot;
END_FUNCTION

FUNCTION_BLOCK CRANE_POSITION
VAR_INPUT
    u_k1 : LREAL; (* u(k-1) *)
    u_k2 : LREAL; (* u(k-2) *)
    u_k3 : LREAL; (* u(k-3) *)
    u_k4 : LREAL; (* u(k-4) *)
    u_k5 : LREAL; (* u(k-5) *)
    x_k1 : LREAL; (* x(k-1) *)
    x_k2 : LREAL; (* x(k-2) *)
    x_k3 : LREAL; (* x(k-3) *)
    m : LREAL; (* m *)
    g : LREAL; (* g *)
    inv_l : LREAL; (* 1/l *)
    ts : LREAL; (* ts *)
END_VAR
VAR_OUTPUT
    y : LREAL; (* one-step prediction of x(k) *)
END_VAR
VAR
    gene1 : LREAL;
    gene2 : LREAL;
    gene3 : LREAL;
    gene4 : LREAL;
    gene5 : LREAL;
    gene6 : LREAL;
END_VAR
gene1 := x_k2;
gene2 := x_k1;
gene3 := u_k1;
gene4 := ts;
gene5 := u_k2;
gene6 := CRANE_POSITION_AQ(u_k5, x_k3);
y := 0.0E0;
y := y + (-9.947E-1) * gene1;
y := y + 1.9947E0 * gene2;
y := y + (-8.1689E-6) * gene3;
y := y + 1.3829E-4 * gene4;
y := y + 2.6866E-5 * gene5;
y := y + (-2.9573E-8) * gene6;
END_FUNCTION_BLOCK
"#;
    assert_eq!(st, expected);
}

#[test]
fn structured_text_shape_for_every_function() {
    let m = random_model(7, Output::Sway, &Symbol::FUNCTIONS);
    let st = export::structured_text(&m, "sway_fb").unwrap();
    // Balanced blocks, every statement terminated, literals in ST form (`1.0E-4`).
    assert_eq!(st.matches("FUNCTION_BLOCK SWAY_FB").count(), 1);
    assert_eq!(st.matches("END_FUNCTION_BLOCK").count(), 1);
    assert_eq!(
        st.matches("\nFUNCTION ").count(),
        st.matches("END_FUNCTION\n").count()
    );
    let opened = st.matches("VAR_INPUT").count()
        + st.matches("VAR_OUTPUT").count()
        + st.matches("\nVAR\n").count();
    assert_eq!(opened, st.matches("END_VAR").count());
    assert_eq!(
        st.matches("IF ").count() - st.matches("ELSIF ").count(),
        st.matches("END_IF;").count()
    );
    for line in st.lines().filter(|l| !l.trim_start().starts_with("(*")) {
        let l = line.trim();
        if l.contains(":=") {
            assert!(l.ends_with(';'), "unterminated: {l}");
        }
        let b = l.as_bytes();
        for w in b.windows(3) {
            let c_exponent =
                w[0].is_ascii_digit() && w[1] == b'e' && (w[2] == b'-' || w[2].is_ascii_digit());
            assert!(!c_exponent, "C-style exponent in ST: {l}");
        }
    }
    assert_eq!(st.matches('(').count(), st.matches(')').count());
}

#[test]
fn non_finite_models_and_bad_names_are_refused() {
    let m = paper_eq15();
    let bad = CraneModel::new(
        m.output(),
        m.terminals().to_vec(),
        m.genes().to_vec(),
        f64::NAN,
        m.weights().to_vec(),
    )
    .unwrap();
    for r in [
        export::c(&bad, "f"),
        export::rust(&bad, "f"),
        export::structured_text(&bad, "f"),
    ] {
        assert!(r.unwrap_err().to_string().contains("not finite"));
    }
    for name in ["", "1abc", "a-b", "a b"] {
        assert!(
            export::c(&m, name)
                .unwrap_err()
                .to_string()
                .contains("not an identifier"),
            "{name}"
        );
    }
}

#[test]
fn latex_and_text_snapshots_of_the_papers_equations() {
    let tex = export::latex(&paper_eq15(), export::WeightStyle::Symbolic);
    let expected = r"\begin{equation}
\begin{split}
x(k) = {}& \theta_{1} x(k-2) + \theta_{2} x(k-1)\\
  &+ \theta_{3} u(k-1) + \theta_{4} t_s\\
  &+ \theta_{5} u(k-2) + \theta_{6} \operatorname{aq}\left(u(k-5), x(k-3)\right)
\end{split}
\end{equation}
\begin{tabular}{lr}
Weight & $x(k)$ \\ \hline
$\theta_{1}$ & $-0.99470$ \\
$\theta_{2}$ & $1.9947$ \\
$\theta_{3}$ & $-8.1689 \times 10^{-6}$ \\
$\theta_{4}$ & $1.3829 \times 10^{-4}$ \\
$\theta_{5}$ & $2.6866 \times 10^{-5}$ \\
$\theta_{6}$ & $-2.9573 \times 10^{-8}$ \\
\end{tabular}
";
    assert_eq!(tex, expected);
    let numeric = export::latex(&paper_eq16(), export::WeightStyle::Numeric { digits: 5 });
    assert!(numeric.contains(r"\alpha(k) = {}& -0.99870 \cdot \alpha(k-2) - 0.10420 \cdot \frac{1}{l} \cdot \alpha(k-1)\\"), "{numeric}");
    assert!(
        numeric
            .contains(r"- 1.5966 \times 10^{-4} \cdot \alpha(k-1) \cdot \alpha(k-1) \cdot u(k-1)"),
        "{numeric}"
    );
    assert_eq!(
        export::text(&paper_eq16()),
        "alpha(k) = 0 - 0.9987 * alpha(k-2) - 0.1042 * 1/l * alpha(k-1) - 0.000010723 * 1/l * u(k-2) + 1.9993 * alpha(k-1) - 0.0000084135 * 1/l * u(k-3) - 0.00015966 * alpha(k-1) * alpha(k-1) * u(k-1)"
    );
}

/// A model of any system (`NarxExport`): channel names that are not identifiers, and two that
/// map to the same identifier, still give C that compiles and predicts bit for bit.
#[test]
fn generic_models_export_to_c_that_matches_the_library() {
    use export::NarxExport;
    use mggp::narx::{Channel, Coupling, NarxSpec};
    let spec = NarxSpec::new(
        vec![Channel::new("pump [V]", 1..=2), Channel::new("a-b", [1])],
        vec![Channel::new("a_b", 1..=2)],
        vec![],
        Coupling::Uncoupled,
    )
    .unwrap();
    let n = spec.regressors(0).len();
    let dir = tempfile::tempdir().unwrap();
    let mut src = String::from("#include <stdio.h>\n");
    let mut main = String::from("int main(void) {\n");
    let mut expected = Vec::new();
    for seed in 0..4u64 {
        let crane = random_model(seed, Output::Position, &Symbol::FUNCTIONS);
        // The same genes over the generic terminals (the random model reads at most its own
        // terminal count; keep the genes whose variables exist here).
        let genes: Vec<_> = crane
            .genes()
            .iter()
            .filter(|g| g.variables().iter().all(|&v| usize::from(v) < n))
            .cloned()
            .collect();
        if genes.is_empty() {
            continue;
        }
        let weights: Vec<f64> = (0..genes.len()).map(|i| 0.5 - i as f64 * 0.25).collect();
        let model = mggp::Model::new(genes, crane.bias(), weights);
        let view = NarxExport {
            spec: &spec,
            output: 0,
            model: &model,
        };
        let name = format!("model{seed}");
        src.push_str(&export::c(&view, &name).unwrap());
        let rows = random_rows(seed, 20, n);
        let _ = writeln!(
            src,
            "static const double rows{seed}[{}][{n}] = {{\n{}}};",
            rows.len(),
            rows_literal(&rows, "{", "}")
        );
        let _ = writeln!(
            main,
            "    for (int r = 0; r < {}; ++r) printf(\"%.17g\\n\", {name}(rows{seed}[r]));",
            rows.len()
        );
        let columns: Vec<Vec<f64>> = (0..n)
            .map(|j| rows.iter().map(|r| r[j]).collect())
            .collect();
        let refs: Vec<&[f64]> = columns.iter().map(Vec::as_slice).collect();
        expected.push(model.predict(&refs));
    }
    assert!(!expected.is_empty());
    main.push_str("    return 0;\n}\n");
    src.push_str(&main);
    let out = compile_and_run_c(dir.path(), "generic", &src);
    let exact = vec![false; expected.len()];
    check_outputs(&out, &expected, &exact, "generic C");
}
