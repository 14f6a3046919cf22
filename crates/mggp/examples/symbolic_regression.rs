//! Symbolic regression with MGGP: recover y = x0·x1 + x0² − 0.5 from a table of samples.
//!
//! Run with `cargo run --release -p mggp --example symbolic_regression`.

use std::ops::ControlFlow;

use gp_core::PrimitiveSet;
use mggp::{Control, Dataset, GenerationStats, MggpConfig, OneStepMse, run};

fn main() -> Result<(), mggp::MggpError> {
    // 400 samples on a 20 × 20 grid of [-1, 1]².
    let (mut x0, mut x1, mut y) = (Vec::new(), Vec::new(), Vec::new());
    for i in 0..20 {
        for j in 0..20 {
            let (a, b) = (i as f64 / 9.5 - 1.0, j as f64 / 9.5 - 1.0);
            x0.push(a);
            x1.push(b);
            y.push(a * b + a * a - 0.5);
        }
    }
    // The paper's function set `+ − × aq` over two named variables.
    let ps = PrimitiveSet::new(["x0", "x1"]);
    let config = MggpConfig {
        generations: 30,
        seed: 1,
        ..MggpConfig::default()
    }
    .validate()?;

    let mut progress = |s: &GenerationStats<'_>| {
        if s.generation.is_multiple_of(10) {
            println!(
                "generation {:3}: best MSE {:.3e}, mean complexity {:.1}, {} genes evaluated",
                s.generation, s.best_error, s.mean_complexity, s.counts.gene_evaluations
            );
        }
        ControlFlow::Continue(())
    };
    let data = Dataset {
        columns: &[&x0, &x1],
        target: &y,
    };
    let control = Control {
        cancel: None,
        observer: Some(&mut progress),
    };
    let result = run(&config, &ps, data, &OneStepMse, control)?;

    println!("Pareto front (complexity, MSE, model):");
    for m in &result.front {
        println!(
            "{:4} {:10.3e}  y = {}",
            m.complexity,
            m.error,
            m.model.to_infix(&ps)
        );
    }
    let best = result.best().expect("a run always has a front");
    println!("LaTeX: {}", best.model.to_latex(&ps));
    // Predict on new data.
    let prediction = best.model.predict(&[&[0.5], &[2.0]]);
    println!(
        "ŷ(0.5, 2) = {:.6} (exact {})",
        prediction[0],
        0.5 * 2.0 + 0.25 - 0.5
    );
    Ok(())
}
