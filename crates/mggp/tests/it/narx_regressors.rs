//! Regressor matrices over several runs: lags never cross run boundaries.

use mggp::narx::{Channel, Coupling, NarxRun, NarxSpec, Regressors, RunConstant, Term};
use proptest::prelude::*;

proptest! {
    #![proptest_config(ProptestConfig { cases: 128, ..ProptestConfig::default() })]

    #[test]
    fn rows_are_exactly_the_in_run_times(
        in_lags in proptest::collection::btree_set(0usize..7, 1..4),
        out_lags in proptest::collection::btree_set(1usize..6, 1..3),
        lens in proptest::collection::vec(0usize..15, 1..5),
        coupled in any::<bool>(),
    ) {
        let coupling = if coupled { Coupling::Coupled } else { Coupling::Uncoupled };
        let spec = NarxSpec::new(
            vec![Channel::new("u", in_lags.iter().copied())],
            vec![Channel::new("y", out_lags.iter().copied()), Channel::new("z", [1])],
            vec![RunConstant::new("c")],
            coupling,
        ).unwrap();
        // Sample values encode (run, channel, k) so any crossing is visible.
        let runs: Vec<NarxRun> = lens.iter().enumerate().map(|(r, &n)| NarxRun {
            name: format!("r{r}"),
            inputs: vec![(0..n).map(|k| (1000 * r + k) as f64).collect()],
            outputs: vec![
                (0..n).map(|k| (1000 * r + 100 + k) as f64).collect(),
                (0..n).map(|k| (1000 * r + 200 + k) as f64).collect(),
            ],
            constants: vec![r as f64 + 0.5],
        }).collect();
        let rs = spec.regressors(0);
        let lag = rs.max_lag();
        match Regressors::build(&spec, 0, &runs) {
            Err(_) => prop_assert!(lens.iter().all(|&n| n <= lag)),
            Ok(reg) => {
                let want: Vec<(usize, usize)> = lens.iter().enumerate()
                    .flat_map(|(r, &n)| (lag..n).map(move |k| (r, k))).collect();
                let got: Vec<(usize, usize)> = reg.rows().iter().map(|x| (x.run, x.k)).collect();
                prop_assert_eq!(got, want);
                for (row, ix) in reg.rows().iter().enumerate() {
                    prop_assert_eq!(reg.target()[row].to_bits(), ((1000 * ix.run + 100 + ix.k) as f64).to_bits());
                    for (v, &t) in rs.terms().iter().enumerate() {
                        let x = reg.columns()[v][row];
                        let expect = match t {
                            Term::Input { lag, .. } => (1000 * ix.run + ix.k - lag) as f64,
                            Term::Output { channel, lag } => (1000 * ix.run + 100 * (channel + 1) + ix.k - lag) as f64,
                            Term::Constant { .. } => ix.run as f64 + 0.5,
                        };
                        prop_assert_eq!(x.to_bits(), expect.to_bits());
                        if let Term::Input { .. } | Term::Output { .. } = t {
                            // Same run: the value's thousands digit is the row's run.
                            prop_assert_eq!((x as usize) / 1000, ix.run);
                        }
                    }
                }
            }
        }
    }
}
