//! `cargo xtask study cascaded-tanks`: the Cascaded Tanks benchmark as a reproducible command
//! that writes its bench record.
//!
//! Protocol of the benchmark (`fixtures/cascaded-tanks/README.md`): free-run simulation of
//! the test record driven by its measured input, the first 50 samples as initialisation, the
//! RMS of `y − ŷ` over the rest, in volts. Everything is chosen on the estimation record
//! alone (its last quarter chooses the model). Each fit is the library's pipeline, exactly
//! what `narx fit` runs (`narx::fit::mggp`, `narx::fit::frols`, `narx::fit::arx`; scores by
//! `narx::evaluate`), with the settings of `docs/CLI.md`'s Cascaded Tanks example: lags
//! `u(k-1..5)`, `y(k-1..2)`, `+ − × aq sqrt`, the free-run objective and choice, the polished
//! FROLS model as a candidate. Each seed's record line gives the chosen model (its origin:
//! evolved, FROLS or hybrid) and the *evolved-only* model beside it, the member the same rule
//! chooses among the evolved ones (what the pipeline chooses with the candidate off). It
//! replaces the study driver `crates/mggp/examples/
//! cascaded_tanks.rs` (its own parser, CSV reader, metrics and hand-assembled loop; at commit
//! 89c0dd5), whose records say so.

use std::fmt::Write as _;
use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use mggp::narx::frols::{FrolsConfig, StopCriterion, TermScore};
use mggp::narx::identify::{IdentifyConfig, Objective, SelectionRule};
use mggp::narx::{Channel, Coupling, NarxRun, NarxSpec};
use narx::{DataArg, NarxModelFile};

/// One seed's line of the record.
struct Row {
    seed: u64,
    rms: f64,
    complexity: usize,
    origin: String,
    evolved_rms: f64,
    evolved_genes: usize,
    evolved_complexity: usize,
    time: std::time::Duration,
}

/// The median and the largest of `values` (at least one).
fn median_max(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let mut sorted: Vec<f64> = values.collect();
    sorted.sort_by(f64::total_cmp);
    let n = sorted.len();
    let median = if n % 2 == 1 {
        sorted[n / 2]
    } else {
        0.5 * (sorted[n / 2 - 1] + sorted[n / 2])
    };
    (median, sorted[n - 1])
}

/// The first test sample scored: samples before it initialise the free run.
const INIT_WINDOW: usize = 50;

/// Usage of the `study` command.
pub const USAGE: &str =
    "usage: cargo xtask study cascaded-tanks [--quick] [--seeds 1,2,3,4,5] [--out DIR]";

/// The `study cascaded-tanks` command's options.
#[derive(Clone, Debug)]
pub struct Study {
    /// A small budget (a smoke test of the command, not the benchmark's figures).
    pub quick: bool,
    /// The evolution seeds.
    pub seeds: Vec<u64>,
    /// The results folder: `RECORD.md` and one model file per seed.
    pub out: PathBuf,
}

impl Study {
    /// Parses the arguments after `study`.
    pub fn parse(args: &[String]) -> Result<Study> {
        let Some((name, args)) = args.split_first() else {
            bail!("study: which study?\n\n{USAGE}");
        };
        if name != "cascaded-tanks" {
            bail!("study {name}: unknown study, expected `cascaded-tanks`\n\n{USAGE}");
        }
        let mut s = Study {
            quick: false,
            seeds: vec![1, 2, 3, 4, 5],
            out: PathBuf::from("results/cascaded-tanks"),
        };
        let mut it = args.iter();
        while let Some(a) = it.next() {
            let mut value = |name: &str| {
                it.next()
                    .cloned()
                    .with_context(|| format!("{name} needs a value"))
            };
            match a.as_str() {
                "--quick" => s.quick = true,
                "--out" => s.out = PathBuf::from(value("--out")?),
                "--seeds" => {
                    let v = value("--seeds")?;
                    s.seeds = v
                        .split(',')
                        .map(|x| x.trim().parse::<u64>())
                        .collect::<Result<_, _>>()
                        .with_context(|| format!("--seeds {v}: expected whole numbers"))?;
                }
                other => bail!("study: unknown option `{other}`\n\n{USAGE}"),
            }
        }
        if s.seeds.is_empty() {
            bail!("--seeds: expected at least one seed");
        }
        Ok(s)
    }

    /// Runs the study and writes the record.
    pub fn run(&self) -> Result<()> {
        let started = Instant::now();
        std::fs::create_dir_all(&self.out)
            .with_context(|| format!("cannot create {}", self.out.display()))?;
        let data = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../fixtures/cascaded-tanks/dataBenchmark.csv"
        );
        let spec = NarxSpec::new(
            vec![Channel::new("u", 1..=5)],
            vec![Channel::new("y", 1..=2)],
            vec![],
            Coupling::Uncoupled,
        )?;
        let run = |arg: String| -> Result<NarxRun> { Ok(DataArg::parse(&arg)?.load(&spec)?) };
        let train = vec![run(format!("{data},u=uEst,y=yEst"))?];
        let validation = vec![run(format!("{data}:768..1024,u=uEst,y=yEst"))?];
        let test = vec![run(format!("{data},u=uVal,y=yVal"))?];
        let config = self.config();
        let score = |file: &NarxModelFile| -> Result<f64> {
            let e = narx::evaluate(file, &test, &[None], INIT_WINDOW)?;
            Ok(e.free_run_rms.context("a free-run score")?[0])
        };

        let mut rows = Vec::new();
        for &seed in &self.seeds {
            let t = Instant::now();
            let mut c = config.clone();
            c.mggp.seed = seed;
            let fit = narx::fit::mggp(&spec, &train, &validation, &c, None)?;
            let found = &fit.system.outputs[0];
            let chosen = found.chosen();
            let rms = score(&fit.file)?;
            fit.file
                .save(&self.out.join(format!("mggp-seed-{seed}.model.json")))?;
            // The member the same pipeline chooses with the FROLS candidate off: the evolution
            // and the evolved members' polish do not depend on the candidate, which joins the
            // front after them.
            let evolved = found.evolved_choice(c.selection);
            let mut evolved_file = fit.file.clone();
            evolved_file.models[0] = narx::fit::stored_member(0, evolved, evolved.model.clone());
            let evolved_rms = score(&evolved_file)?;
            evolved_file.save(&self.out.join(format!("evolved-seed-{seed}.model.json")))?;
            eprintln!(
                "[cascaded-tanks] seed {seed}: test free-run RMS {rms:.4} V ({}), evolved only \
                 {evolved_rms:.4} V ({:.1} s)",
                chosen.origin,
                t.elapsed().as_secs_f64()
            );
            rows.push(Row {
                seed,
                rms,
                complexity: chosen.complexity,
                origin: chosen.origin.to_string(),
                evolved_rms,
                evolved_genes: evolved.model.genes().len(),
                evolved_complexity: evolved.complexity,
                time: t.elapsed(),
            });
        }
        let t = Instant::now();
        let frols = narx::fit::frols(
            &spec,
            &train,
            &frols_config(),
            Some(&config),
            config.horizon.divergence_factor,
        )?;
        let frols_rms = score(&frols.file)?;
        let frols_time = t.elapsed();
        let arx = narx::fit::arx(&spec, &train, &validation, config.horizon.divergence_factor)?;
        let arx_rms = score(&arx.file)?;

        let mut r = String::new();
        writeln!(
            r,
            "# Cascaded Tanks by `cargo xtask study cascaded-tanks{}`\n",
            if self.quick { " --quick" } else { "" }
        )?;
        writeln!(
            r,
            "Protocol: free run of the test record (`uVal`, `yVal`) after {INIT_WINDOW} samples of \
             initialisation, RMS in V; every choice on the estimation record (`uEst`, `yEst`; rows \
             768..1024 choose the model). Data: `fixtures/cascaded-tanks/dataBenchmark.csv`.\n"
        )?;
        writeln!(
            r,
            "Settings (`narx::fit::mggp`, the pipeline `narx fit` runs): lags `u(k-1..5)`, \
             `y(k-1..2)`, functions {:?}, objective {:?}, choice {:?}, population {}, {} \
             generations, polish {} iterations, the polished FROLS model (degree {}, {:?}, \
             {:?}) as a candidate. Machine: {}, {} logical CPUs, shared with other work; run \
             on {} (UTC); {}.\n",
            config.functions,
            config.objective,
            config.selection,
            config.mggp.population_size,
            config.mggp.generations,
            config.polish_iterations,
            frols_config().degree,
            frols_config().criterion,
            frols_config().score,
            cpu_model(),
            std::thread::available_parallelism().map_or(1, std::num::NonZeroUsize::get),
            today(),
            if self.quick {
                "**quick** budget: a smoke test, not the benchmark's figures"
            } else {
                "full budget"
            },
        )?;
        writeln!(
            r,
            "| seed | chosen: test free-run RMS (V) | complexity | origin | evolved only: test \
             free-run RMS (V) | genes | complexity | wall time (s) |\n\
             |---:|---:|---:|---|---:|---:|---:|---:|"
        )?;
        for row in &rows {
            writeln!(
                r,
                "| {} | {:.4} | {} | {} | {:.4} | {} | {} | {:.1} |",
                row.seed,
                row.rms,
                row.complexity,
                row.origin,
                row.evolved_rms,
                row.evolved_genes,
                row.evolved_complexity,
                row.time.as_secs_f64()
            )?;
        }
        let (median, max) = median_max(rows.iter().map(|r| r.rms));
        let (evolved_median, evolved_max) = median_max(rows.iter().map(|r| r.evolved_rms));
        writeln!(
            r,
            "\nChosen: median {median:.4} V, max {max:.4} V over {} seed(s). Evolved only (the \
             member chosen among the evolved ones by the same rule, what the pipeline chooses \
             with the FROLS candidate off): median {evolved_median:.4} V, max \
             {evolved_max:.4} V.\n",
            rows.len()
        )?;
        writeln!(
            r,
            "Baselines on the same protocol: FROLS alone (the candidate above, polished) \
             {frols_rms:.4} V ({:.1} s); ARX with bias, orders chosen on the validation part \
             (na {}, nb {}, nk {}) {arx_rms:.4} V.\n",
            frols_time.as_secs_f64(),
            arx.choice.config.orders.na,
            arx.choice.config.orders.nb,
            arx.choice.config.orders.nk,
        )?;
        writeln!(
            r,
            "Total wall time {:.1} s. Model files: `mggp-seed-N.model.json` (chosen) and \
             `evolved-seed-N.model.json` (evolved only) beside this record.",
            started.elapsed().as_secs_f64()
        )?;
        let path = self.out.join("RECORD.md");
        crane_model::write_atomic(&path, r.as_bytes())
            .with_context(|| format!("writing {}", path.display()))?;
        eprintln!("study: wrote {}", path.display());
        Ok(())
    }

    /// The identification settings: `docs/CLI.md`'s Cascaded Tanks example (the defaults
    /// but for the free run, `sqrt` and the FROLS candidate); a small budget with `--quick`.
    fn config(&self) -> IdentifyConfig {
        let mut c = IdentifyConfig {
            functions: [
                gp_core::PrimitiveSet::PAPER_FUNCTIONS.as_slice(),
                &[gp_core::Symbol::Sqrt],
            ]
            .concat(),
            objective: Objective::FreeRun,
            selection: SelectionRule::ParsimoniousFreeRun,
            frols_candidate: Some(frols_config()),
            ..IdentifyConfig::default()
        };
        if self.quick {
            c.mggp.population_size = 30;
            c.mggp.generations = 3;
            c.polish_iterations = 5;
        }
        c
    }
}

/// The FROLS settings of the candidate and the baseline: the defaults (degree 3, AIC over at
/// most 30 terms, the one-step error reduction ratio).
fn frols_config() -> FrolsConfig {
    let c = FrolsConfig::default();
    debug_assert!(c.criterion == StopCriterion::Aic && c.score == TermScore::OneStepErr);
    c
}

/// Today's date (UTC) as `YYYY-MM-DD`, from the system clock (the civil-from-days algorithm of
/// Howard Hinnant's `chrono`-compatible date library).
fn today() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    let z = (secs / 86_400) as i64 + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!("{year:04}-{month:02}-{day:02}")
}

/// The processor's model name, from `/proc/cpuinfo` where there is one.
fn cpu_model() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|m| m.trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_and_max_of_odd_and_even_counts() {
        assert_eq!(median_max([0.4, 0.1, 0.3].into_iter()), (0.3, 0.4));
        assert_eq!(median_max([0.4, 0.1, 0.3, 0.2].into_iter()), (0.25, 0.4));
    }

    #[test]
    fn arguments_parse_and_bad_ones_are_refused() {
        let args = |a: &[&str]| a.iter().map(|s| s.to_string()).collect::<Vec<_>>();
        let s = Study::parse(&args(&["cascaded-tanks", "--quick", "--seeds", "3,4"])).unwrap();
        assert!(s.quick && s.seeds == [3, 4]);
        assert!(Study::parse(&args(&["silverbox"])).is_err());
        assert!(Study::parse(&args(&[])).is_err());
        assert!(Study::parse(&args(&["cascaded-tanks", "--seeds", "x"])).is_err());
    }
}
