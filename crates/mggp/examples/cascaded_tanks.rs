//! Study driver for the Cascaded Tanks benchmark (issue 14, item 7): which settings of the
//! existing identification machinery (MGGP with a horizon or free-run objective, LM polish,
//! a choice on estimation data) give a low free-run RMS on the test data.
//!
//! Protocol (`../shared/data/cascaded-tanks/README.md`): free-run simulation of the test run
//! driven by the measured test input; the measured outputs of the first 50 test samples are
//! the initialisation window, the score is the RMS of `y − ŷ` over samples 50..1023, in
//! volts. Everything (structure, hyper-parameters, front member) is chosen on the
//! estimation record only: its last `--val-frac` is the validation part.
//!
//! ```text
//! cargo run --release -p mggp --example cascaded_tanks -- \
//!     --data ../shared/data/cascaded-tanks/dataBenchmark.csv --seeds 1,2,3,4,5 \
//!     --objective free --functions add,sub,mul,aq,sqrt
//! cargo run --release -p mggp --example cascaded_tanks -- --data ... --arx
//! ```
//!
//! `--help` lists every option with its default. The test RMS of every front member is
//! printed as a diagnostic (`--front`); it never enters the choice.

use std::ops::ControlFlow;
use std::time::Instant;

use gp_core::{ConstantSpec, PrimitiveSet, Symbol, Tree};
use mggp::narx::{
    ArxConfig, ArxOrders, Channel, Coupling, HorizonConfig, HorizonFitness, JacobianMode,
    MetricsSummary, NarxRun, NarxSpec, Predictor, RefineFilter, Regressors, StartSelection,
};
use mggp::{Control, Dataset, MggpConfig, Model};
use nlls::LevenbergMarquardt;

/// The first test sample that is scored: samples `0..INIT_WINDOW` initialise the model.
const INIT_WINDOW: usize = 50;

const HELP: &str = "\
cascaded_tanks: Cascaded Tanks study driver (free-run test RMS, protocol of the data README)

  --data PATH          dataBenchmark.csv [../shared/data/cascaded-tanks/dataBenchmark.csv]
  --seeds LIST         evolution seeds, comma-separated [1,2,3,4,5]
  --arx                fit the least-squares ARX grid instead of MGGP
  --arx-bias B         ARX with bias: true|false|both [both]
  --objective O        evolution objective: free (free run) or a horizon P [free]
  --polish-objective O objective of the final polish: free or P [same as --objective]
  --evo-starts S       starts of a horizon objective in evolution: all | sub:SEG:FRAC [all]
  --functions LIST     add,sub,mul,aq,sqrt,tanh,square,neg [add,sub,mul,aq]
  --u-lags A..B        input lags [1..3]
  --y-lags A..B        output lags [1..3]
  --pop N              population [200]
  --gens N             generations [100]
  --max-genes N        genes per individual [8]
  --max-depth N        gene depth limit [7]
  --lm N               LM iterations per refined candidate in evolution (0: none) [10]
  --refine-per-gen N   refined candidates per generation [4]
  --filter F           default (one-step NMSE <= 1e-3) | never | always | a threshold [always]
  --polish N           LM iterations of the final polish (0: none) [50]
  --polish-members N   front members polished (lowest evolution error first) [8]
  --seed-ind S         seed individuals: none | linear | sqrt (linear, and y, sqrt(y), u genes)
                       | sqrt-only (the second alone) [none]
  --val-frac F         last fraction of the estimation record used for the choice [0.25]
  --train T            head (estimation minus validation part) | all [head]
  --choice C           free (validation free-run RMS) | theil:K (k-step Theil) [free]
  --tol T              parsimony tolerance of the choice, relative [0.0]
  --constants W:LO:HI  ephemeral random constants: relative weight among the terminals (each
                       variable weighs 1), drawn uniformly from [LO, HI) [none]
  --refit              after the choice, refine the chosen model's weights by a free-run LM
                       (--polish iterations) on the whole estimation record; report that
  --front              print every front member (with its test RMS, diagnostic only)
  --tune-constants     after the polish of each polished member, tune its bias, weights and
                       the constants inside its genes (mggp::narx::tune_constants, --polish
                       iterations, on the polish objective); pairs with --constants
  --sqrt-offsets       with --tune-constants: before tuning, rewrite every sqrt(a) of a
                       polished member as sqrt(a + c), c = 0 (the same model), so the level
                       offset of a Torricelli outflow can be tuned
";

#[derive(Clone, Copy, Debug, PartialEq)]
enum Objective {
    Free,
    Horizon(usize),
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Choice {
    FreeRun,
    Theil(usize),
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum SeedInd {
    None,
    Linear,
    Sqrt,
    SqrtOnly,
}

#[derive(Clone, Debug)]
struct Opts {
    data: String,
    seeds: Vec<u64>,
    arx: bool,
    arx_bias: Vec<bool>,
    objective: Objective,
    polish_objective: Option<Objective>,
    evo_starts: StartSelection,
    functions: Vec<Symbol>,
    u_lags: Vec<usize>,
    y_lags: Vec<usize>,
    pop: usize,
    gens: usize,
    max_genes: usize,
    max_depth: usize,
    lm: usize,
    refine_per_gen: usize,
    filter: RefineFilter,
    polish: usize,
    polish_members: usize,
    seed_ind: SeedInd,
    val_frac: f64,
    train_all: bool,
    choice: Choice,
    tol: f64,
    front: bool,
    refit: bool,
    constants: Option<ConstantSpec>,
    tune_constants: bool,
    sqrt_offsets: bool,
}

impl Default for Opts {
    fn default() -> Self {
        Opts {
            data: "../shared/data/cascaded-tanks/dataBenchmark.csv".into(),
            seeds: vec![1, 2, 3, 4, 5],
            arx: false,
            arx_bias: vec![false, true],
            objective: Objective::Free,
            polish_objective: None,
            evo_starts: StartSelection::All,
            functions: PrimitiveSet::PAPER_FUNCTIONS.to_vec(),
            u_lags: vec![1, 2, 3],
            y_lags: vec![1, 2, 3],
            pop: 200,
            gens: 100,
            max_genes: 8,
            max_depth: 7,
            lm: 10,
            refine_per_gen: 4,
            filter: RefineFilter::Always,
            polish: 50,
            polish_members: 8,
            seed_ind: SeedInd::None,
            val_frac: 0.25,
            train_all: false,
            choice: Choice::FreeRun,
            tol: 0.0,
            front: false,
            refit: false,
            constants: None,
            tune_constants: false,
            sqrt_offsets: false,
        }
    }
}

fn parse_objective(s: &str) -> Result<Objective, String> {
    if s == "free" {
        return Ok(Objective::Free);
    }
    match s.parse::<usize>() {
        Ok(p) if p > 0 => Ok(Objective::Horizon(p)),
        _ => Err(format!(
            "objective `{s}`: expected `free` or a horizon P >= 1"
        )),
    }
}

fn parse_lags(s: &str) -> Result<Vec<usize>, String> {
    let bad = || format!("lags `{s}`: expected A..B (inclusive) or a comma list");
    if let Some((a, b)) = s.split_once("..") {
        let (a, b): (usize, usize) = (a.parse().map_err(|_| bad())?, b.parse().map_err(|_| bad())?);
        if a > b {
            return Err(bad());
        }
        Ok((a..=b).collect())
    } else {
        s.split(',').map(|v| v.parse().map_err(|_| bad())).collect()
    }
}

fn parse_function(s: &str) -> Result<Symbol, String> {
    Ok(match s {
        "add" => Symbol::Add,
        "sub" => Symbol::Sub,
        "mul" => Symbol::Mul,
        "aq" => Symbol::Aq,
        "sqrt" => Symbol::Sqrt,
        "tanh" => Symbol::Tanh,
        "square" => Symbol::Square,
        "neg" => Symbol::Neg,
        _ => {
            return Err(format!(
                "function `{s}`: expected add, sub, mul, aq, sqrt, tanh, square or neg"
            ));
        }
    })
}

fn parse_args() -> Result<Opts, String> {
    let mut o = Opts::default();
    let mut args = std::env::args().skip(1);
    while let Some(flag) = args.next() {
        if flag == "--help" || flag == "-h" {
            print!("{HELP}");
            std::process::exit(0);
        }
        if flag == "--arx" {
            o.arx = true;
            continue;
        }
        if flag == "--front" {
            o.front = true;
            continue;
        }
        if flag == "--refit" {
            o.refit = true;
            continue;
        }
        if flag == "--tune-constants" {
            o.tune_constants = true;
            continue;
        }
        if flag == "--sqrt-offsets" {
            o.sqrt_offsets = true;
            continue;
        }
        let value = args
            .next()
            .ok_or_else(|| format!("option {flag} needs a value (see --help)"))?;
        let num = |v: &str| -> Result<usize, String> {
            v.parse()
                .map_err(|_| format!("{flag} `{v}`: expected a non-negative integer"))
        };
        let real = |v: &str| -> Result<f64, String> {
            v.parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| format!("{flag} `{v}`: expected a finite number"))
        };
        match flag.as_str() {
            "--data" => o.data = value,
            "--seeds" => {
                o.seeds = value
                    .split(',')
                    .map(|s| {
                        s.parse()
                            .map_err(|_| format!("--seeds `{value}`: expected integers"))
                    })
                    .collect::<Result<_, _>>()?;
            }
            "--arx-bias" => {
                o.arx_bias = match value.as_str() {
                    "true" => vec![true],
                    "false" => vec![false],
                    "both" => vec![false, true],
                    _ => {
                        return Err(format!(
                            "--arx-bias `{value}`: expected true, false or both"
                        ));
                    }
                }
            }
            "--objective" => o.objective = parse_objective(&value)?,
            "--polish-objective" => o.polish_objective = Some(parse_objective(&value)?),
            "--evo-starts" => {
                o.evo_starts = if value == "all" {
                    StartSelection::All
                } else {
                    let parts: Vec<&str> = value.split(':').collect();
                    match parts.as_slice() {
                        ["sub", seg, frac] => StartSelection::Subsample {
                            segment_len: num(seg)?,
                            fraction: real(frac)?,
                            seed: 0,
                        },
                        _ => {
                            return Err(format!(
                                "--evo-starts `{value}`: expected all or sub:SEG:FRAC"
                            ));
                        }
                    }
                }
            }
            "--functions" => {
                o.functions = value
                    .split(',')
                    .map(parse_function)
                    .collect::<Result<_, _>>()?
            }
            "--u-lags" => o.u_lags = parse_lags(&value)?,
            "--y-lags" => o.y_lags = parse_lags(&value)?,
            "--pop" => o.pop = num(&value)?,
            "--gens" => o.gens = num(&value)?,
            "--max-genes" => o.max_genes = num(&value)?,
            "--max-depth" => o.max_depth = num(&value)?,
            "--lm" => o.lm = num(&value)?,
            "--refine-per-gen" => o.refine_per_gen = num(&value)?,
            "--filter" => {
                o.filter = match value.as_str() {
                    "default" => RefineFilter::default(),
                    "never" => RefineFilter::Never,
                    "always" => RefineFilter::Always,
                    v => RefineFilter::OneStepNmseBelow(real(v)?),
                }
            }
            "--polish" => o.polish = num(&value)?,
            "--polish-members" => o.polish_members = num(&value)?,
            "--seed-ind" => {
                o.seed_ind = match value.as_str() {
                    "none" => SeedInd::None,
                    "linear" => SeedInd::Linear,
                    "sqrt" => SeedInd::Sqrt,
                    "sqrt-only" => SeedInd::SqrtOnly,
                    _ => {
                        return Err(format!(
                            "--seed-ind `{value}`: expected none, linear or sqrt"
                        ));
                    }
                }
            }
            "--val-frac" => {
                o.val_frac = real(&value)?;
                if !(0.05..=0.6).contains(&o.val_frac) {
                    return Err(format!("--val-frac {value}: expected 0.05..0.6"));
                }
            }
            "--train" => {
                o.train_all = match value.as_str() {
                    "head" => false,
                    "all" => true,
                    _ => return Err(format!("--train `{value}`: expected head or all")),
                }
            }
            "--choice" => {
                o.choice = if value == "free" {
                    Choice::FreeRun
                } else if let Some(k) = value.strip_prefix("theil:") {
                    Choice::Theil(num(k)?.max(1))
                } else {
                    return Err(format!("--choice `{value}`: expected free or theil:K"));
                }
            }
            "--tol" => o.tol = real(&value)?,
            "--constants" => {
                let parts: Vec<&str> = value.split(':').collect();
                let [w, lo, hi] = parts.as_slice() else {
                    return Err(format!("--constants `{value}`: expected WEIGHT:LOW:HIGH"));
                };
                o.constants = Some(ConstantSpec {
                    weight: real(w)?,
                    low: real(lo)?,
                    high: real(hi)?,
                });
            }
            _ => return Err(format!("unknown option {flag} (see --help)")),
        }
    }
    if o.sqrt_offsets && !o.tune_constants {
        return Err("--sqrt-offsets needs --tune-constants (the offsets start at 0)".into());
    }
    Ok(o)
}

/// The four series of `dataBenchmark.csv`.
struct Data {
    u_est: Vec<f64>,
    u_val: Vec<f64>,
    y_est: Vec<f64>,
    y_val: Vec<f64>,
}

/// Reads the benchmark file by hand: a quoted header `uEst,uVal,yEst,yVal,Ts`, then rows of
/// at least four numbers (the `Ts` column is filled on the first row only).
fn read_data(path: &str) -> Result<Data, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{path}: {e}"))?;
    let mut lines = text.lines();
    let header = lines.next().ok_or_else(|| format!("{path}: empty file"))?;
    let names: Vec<String> = header
        .split(',')
        .map(|s| s.trim().trim_matches('"').to_string())
        .collect();
    if names.len() < 4 || names[..4] != ["uEst", "uVal", "yEst", "yVal"] {
        return Err(format!(
            "{path}:1: header {names:?}, expected uEst, uVal, yEst, yVal first"
        ));
    }
    let mut d = Data {
        u_est: vec![],
        u_val: vec![],
        y_est: vec![],
        y_val: vec![],
    };
    for (i, line) in lines.enumerate() {
        let line = line.trim();
        if line.is_empty() {
            continue;
        }
        let fields: Vec<&str> = line.split(',').collect();
        if fields.len() < 4 {
            return Err(format!(
                "{path}:{}: {} fields, expected at least 4",
                i + 2,
                fields.len()
            ));
        }
        let mut v = [0.0; 4];
        for (c, slot) in v.iter_mut().enumerate() {
            *slot = fields[c]
                .trim()
                .parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| {
                    format!(
                        "{path}:{}: column {} `{}` is not a finite number",
                        i + 2,
                        names[c],
                        fields[c]
                    )
                })?;
        }
        d.u_est.push(v[0]);
        d.u_val.push(v[1]);
        d.y_est.push(v[2]);
        d.y_val.push(v[3]);
    }
    if d.u_est.len() < 200 {
        return Err(format!(
            "{path}: {} rows, expected the benchmark's 1024",
            d.u_est.len()
        ));
    }
    Ok(d)
}

fn run(name: &str, u: &[f64], y: &[f64]) -> NarxRun {
    NarxRun {
        name: name.into(),
        inputs: vec![u.to_vec()],
        outputs: vec![y.to_vec()],
        constants: vec![],
    }
}

/// The estimation runs. The validation run holds `lag` measured samples before its first
/// scored sample `v0 = n − round(val_frac · n)`, so the free run of a model with that largest
/// lag starts at `v0` from measured outputs only, as the test run does at sample 50.
struct Split {
    train: NarxRun,
    val: NarxRun,
}

fn split(d: &Data, val_frac: f64, lag: usize, train_all: bool) -> Split {
    let n = d.u_est.len();
    let v0 = n - (val_frac * n as f64).round() as usize;
    let t_end = if train_all { n } else { v0 };
    Split {
        train: run("estimation head", &d.u_est[..t_end], &d.y_est[..t_end]),
        val: run(
            "estimation tail",
            &d.u_est[v0 - lag..],
            &d.y_est[v0 - lag..],
        ),
    }
}

fn rms(a: &[f64], b: &[f64]) -> f64 {
    let s: f64 = a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum();
    (s / a.len() as f64).sqrt()
}

/// Free-run RMS of `model` on `r` from its sample `max_lag` on (measured outputs before);
/// infinity when the simulation diverges.
fn free_rms(spec: &NarxSpec, model: &Model, r: &NarxRun) -> f64 {
    let Ok(p) = Predictor::single(spec, 0, model) else {
        return f64::INFINITY;
    };
    match p.simulate(r) {
        Ok(s) => {
            let e = rms(s.measured(r, 0), &s.values[0]);
            if e.is_finite() { e } else { f64::INFINITY }
        }
        Err(_) => f64::INFINITY,
    }
}

/// The benchmark score: free run of the test record from sample 50, initialised with the
/// measured outputs before it, RMS over samples 50..1023 (V).
fn test_rms(spec: &NarxSpec, model: &Model, d: &Data) -> f64 {
    let lag = spec.max_lag();
    let from = INIT_WINDOW - lag;
    free_rms(
        spec,
        model,
        &run("test", &d.u_val[from..], &d.y_val[from..]),
    )
}

/// Diagnostic of the test free run: the RMS over the samples where the sensor is below its
/// 10 V saturation, the RMS over the saturated ones, and the largest simulated value.
fn test_breakdown(spec: &NarxSpec, model: &Model, d: &Data) -> (f64, f64, f64) {
    let lag = spec.max_lag();
    let from = INIT_WINDOW - lag;
    let r = run("test", &d.u_val[from..], &d.y_val[from..]);
    let Ok(p) = Predictor::single(spec, 0, model) else {
        return (f64::NAN, f64::NAN, f64::NAN);
    };
    let Ok(s) = p.simulate(&r) else {
        return (f64::NAN, f64::NAN, f64::NAN);
    };
    let (mut a, mut b) = ((0.0, 0usize), (0.0, 0usize));
    for (y, yh) in s.measured(&r, 0).iter().zip(&s.values[0]) {
        let e = (y - yh) * (y - yh);
        let slot = if *y >= 9.99 { &mut b } else { &mut a };
        slot.0 += e;
        slot.1 += 1;
    }
    let top = s.values[0]
        .iter()
        .copied()
        .fold(f64::NEG_INFINITY, f64::max);
    (
        (a.0 / a.1 as f64).sqrt(),
        (b.0 / b.1.max(1) as f64).sqrt(),
        top,
    )
}

/// Mean Theil coefficient of the `k`-step prediction on `r`; infinity when it fails.
fn theil(spec: &NarxSpec, model: &Model, r: &NarxRun, k: usize) -> f64 {
    let Ok(p) = Predictor::single(spec, 0, model) else {
        return f64::INFINITY;
    };
    match p.k_step_metrics(std::slice::from_ref(r), k) {
        Ok(m) => {
            let t = MetricsSummary::of(&m[0]).mean.theil;
            if t.is_finite() { t } else { f64::INFINITY }
        }
        Err(_) => f64::INFINITY,
    }
}

fn variance(y: &[f64]) -> f64 {
    let n = y.len() as f64;
    let mean = y.iter().sum::<f64>() / n;
    y.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / n
}

fn median(v: &[f64]) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let n = s.len();
    if n % 2 == 1 {
        s[n / 2]
    } else {
        0.5 * (s[n / 2 - 1] + s[n / 2])
    }
}

fn narx_spec(u_lags: &[usize], y_lags: &[usize]) -> Result<NarxSpec, String> {
    // The test free run is initialised inside the first 50 samples only.
    if let Some(&l) = u_lags
        .iter()
        .chain(y_lags)
        .max()
        .filter(|&&l| l > INIT_WINDOW)
    {
        return Err(format!(
            "lag {l}: the protocol initialises from the first {INIT_WINDOW} test samples, so lags are at most {INIT_WINDOW}"
        ));
    }
    NarxSpec::new(
        vec![Channel::new("u", u_lags.iter().copied())],
        vec![Channel::new("y", y_lags.iter().copied())],
        vec![],
        Coupling::Uncoupled,
    )
    .map_err(|e| e.to_string())
}

fn horizon_config(
    obj: Objective,
    train: &NarxRun,
    lag: usize,
    starts: StartSelection,
) -> HorizonConfig {
    let (horizon, starts) = match obj {
        // One start per run, iterated to its end: free-run simulation.
        Objective::Free => (train.len() - lag, StartSelection::All),
        Objective::Horizon(p) => (p, starts),
    };
    HorizonConfig {
        horizon,
        starts,
        jacobian: JacobianMode::Exact,
        ..HorizonConfig::default()
    }
}

/// The ARX grid: orders na, nb in 1..=5, delay nk in 0..=2, with and without bias; fitted on
/// the training part, chosen by the validation free-run RMS.
fn arx_study(o: &Opts, d: &Data) -> Result<(), String> {
    println!("ARX grid (least squares on the training part; free-run RMS in V)");
    println!(
        "{:>4} {:>3} {:>3} {:>3} {:>10} {:>10} {:>10} {:>12}",
        "bias", "na", "nb", "nk", "train", "val", "test", "1-step NMSE"
    );
    let mut best: Vec<(bool, f64, f64, ArxOrders)> = Vec::new();
    for &bias in &o.arx_bias {
        let mut row_best: Option<(f64, f64, ArxOrders)> = None;
        for na in 1..=5 {
            for nb in 1..=5 {
                for nk in 0..=2 {
                    let orders = ArxOrders { na, nb, nk };
                    let lag = na.max(nk + nb - 1);
                    let s = split(d, o.val_frac, lag, o.train_all);
                    let base = narx_spec(&[1], &[1])?;
                    let config = ArxConfig {
                        orders,
                        coupling: Coupling::Uncoupled,
                        bias,
                    };
                    let arx = mggp::narx::fit_arx(&base, std::slice::from_ref(&s.train), &config)
                        .map_err(|e| e.to_string())?;
                    let spec = arx.spec().clone();
                    assert_eq!(spec.max_lag(), lag, "ARX lag bookkeeping");
                    let m = &arx.models()[0];
                    let tr = free_rms(&spec, m, &s.train);
                    let va = free_rms(&spec, m, &s.val);
                    let te = test_rms(&spec, m, d);
                    // The quantity RefineFilter::OneStepNmseBelow compares with its threshold.
                    let nmse = arx.fits()[0].mse / variance(&s.train.outputs[0]);
                    println!(
                        "{bias:>4} {na:>3} {nb:>3} {nk:>3} {tr:>10.4} {va:>10.4} {te:>10.4} {nmse:>12.3e}"
                    );
                    if row_best.is_none_or(|(v, _, _)| va < v) {
                        row_best = Some((va, te, orders));
                    }
                }
            }
        }
        if let Some((va, te, orders)) = row_best {
            best.push((bias, va, te, orders));
        }
    }
    for (bias, va, te, o) in best {
        println!(
            "chosen on validation: bias {bias}, na {} nb {} nk {}: validation {va:.4} V, test {te:.4} V",
            o.na, o.nb, o.nk
        );
    }
    Ok(())
}

/// Seed individuals over the regressors `u(k-·)`, then `y(k-·)`.
fn seed_individuals(o: &Opts) -> Vec<Vec<Tree>> {
    let nu = o.u_lags.len();
    let leaf = |v: usize| Tree::leaf(Symbol::Var(v as u16));
    let ys: Vec<usize> = (nu..nu + o.y_lags.len()).collect();
    let us: Vec<usize> = (0..nu).collect();
    let linear: Vec<Tree> = ys
        .iter()
        .chain(&us)
        .map(|&v| leaf(v))
        .take(o.max_genes)
        .collect();
    match o.seed_ind {
        SeedInd::None => vec![],
        SeedInd::Linear => vec![linear],
        SeedInd::Sqrt | SeedInd::SqrtOnly => {
            // Torricelli outflow: the level changes with sqrt of the levels.
            let mut s: Vec<Tree> = ys
                .iter()
                .take(2)
                .flat_map(|&v| {
                    [
                        leaf(v),
                        Tree::from_postfix(&[Symbol::Var(v as u16), Symbol::Sqrt]).expect("valid"),
                    ]
                })
                .collect();
            s.extend(us.iter().take(2).map(|&v| leaf(v)));
            s.truncate(o.max_genes);
            if o.seed_ind == SeedInd::SqrtOnly {
                vec![s]
            } else {
                vec![linear, s]
            }
        }
    }
}

struct Member {
    model: Model,
    complexity: usize,
    evo_error: f64,
    train_rms: f64,
    val_rms: f64,
    val_theil: f64,
    test: f64,
}

/// The LM solver of evolution, polish and refit with at most `iterations` iterations:
/// `nlls`'s Nielsen preset, the solver every figure of the study record was measured with
/// (`nlls`'s default has since become Moré's trust region, which changes the fits).
fn solver(iterations: usize) -> LevenbergMarquardt {
    LevenbergMarquardt::nielsen_v1().with_max_iterations(iterations)
}

/// The primitive set of the run: the spec's regressors, `--functions`, and the ephemeral
/// constants of `--constants` when given. (Until this function the driver parsed
/// `--constants` but built the set without them, so row 9c of the study record ran without
/// constants.)
fn primitive_set(o: &Opts, spec: &NarxSpec) -> Result<PrimitiveSet, String> {
    let mut ps = spec
        .regressors(0)
        .primitive_set()
        .with_functions(&o.functions);
    if let Some(c) = &o.constants {
        ps = ps.with_constants(c.clone());
    }
    ps.validate()
        .map_err(|e| format!("--functions/--constants: {e}"))?;
    Ok(ps)
}

/// Number of ephemeral constants in the genes of `model`.
fn constant_count(model: &Model) -> usize {
    model
        .genes()
        .iter()
        .flat_map(Tree::symbols)
        .filter(|s| matches!(s, Symbol::Const(_)))
        .count()
}

/// `model` with every `sqrt(a)` of its genes written `sqrt(a + 0)`: the same predictions
/// (`a + 0.0 == a`), one more constant per `sqrt` for `--tune-constants` to tune.
fn with_sqrt_offsets(model: &Model) -> Model {
    let genes = model
        .genes()
        .iter()
        .map(|g| {
            let mut post = Vec::with_capacity(g.len());
            for s in g.symbols() {
                if s == Symbol::Sqrt {
                    // Postfix: the argument is the subtree just before the sqrt.
                    post.extend([Symbol::Const(0.0), Symbol::Add]);
                }
                post.push(s);
            }
            Tree::from_postfix(&post).expect("adding + 0 under a sqrt keeps a valid tree")
        })
        .collect();
    Model::new(genes, model.bias(), model.weights().to_vec())
}

/// What `--tune-constants` did over the polished members of one fit.
#[derive(Default)]
struct TuneTally {
    members: usize,
    constants: usize,
    before: f64,
    after: f64,
    time: std::time::Duration,
    /// Per tuned member with constants: (constants, LM iterations, termination).
    runs: Vec<(usize, usize, String)>,
}

impl TuneTally {
    /// Tunes `model` (already polished) on `polish`'s objective; keeps it when tuning fails.
    fn tune(
        &mut self,
        polish: &HorizonFitness<'_>,
        model: Model,
        lm: &LevenbergMarquardt,
    ) -> Model {
        let t = Instant::now();
        let out = match mggp::narx::tune_constants(polish, &model, lm) {
            Ok((tuned, r)) => {
                self.members += 1;
                self.constants += r.constants;
                self.before += r.initial_cost;
                self.after += r.final_cost;
                if r.constants > 0 {
                    let (it, term) = r.lm.as_ref().map_or((0, "diverged start".into()), |l| {
                        (l.iterations, format!("{:?}", l.termination))
                    });
                    self.runs.push((r.constants, it, term));
                }
                tuned
            }
            Err(e) => {
                eprintln!("  constant tuning failed ({e}); the polished model stays");
                model
            }
        };
        self.time += t.elapsed();
        out
    }
}

fn mggp_fit(o: &Opts, d: &Data, seed: u64) -> Result<(f64, f64, usize), String> {
    let spec = narx_spec(&o.u_lags, &o.y_lags)?;
    let lag = spec.max_lag();
    let s = split(d, o.val_frac, lag, o.train_all);
    let runs = std::slice::from_ref(&s.train);
    let regressors = Regressors::build(&spec, 0, runs).map_err(|e| e.to_string())?;
    let ps = primitive_set(o, &spec)?;
    let columns = regressors.column_refs();
    let config = MggpConfig {
        population_size: o.pop,
        generations: o.gens,
        max_genes: o.max_genes,
        max_depth: o.max_depth,
        // PTC2 starts no deeper than the limit of the offspring.
        init_max_depth: o.max_depth.min(MggpConfig::default().init_max_depth),
        seed,
        ..MggpConfig::default()
    }
    .validate()
    .map_err(|e| e.to_string())?;
    let fitness = HorizonFitness::new(
        &spec,
        runs,
        0,
        horizon_config(o.objective, &s.train, lag, o.evo_starts),
    )
    .with_solver(solver(o.lm.max(1)))
    .with_filter(o.filter)
    .with_refine_limit(if o.lm == 0 { 0 } else { o.refine_per_gen });
    let t0 = Instant::now();
    let mut observer = |_: &mggp::GenerationStats<'_>| ControlFlow::Continue(());
    let result = mggp::run_seeded(
        &config,
        &ps,
        Dataset {
            columns: &columns,
            target: regressors.target(),
        },
        &fitness,
        Control {
            cancel: None,
            observer: Some(&mut observer),
        },
        &seed_individuals(o),
    )
    .map_err(|e| e.to_string())?;
    let evolution = t0.elapsed();
    let report = fitness.report();

    let t1 = Instant::now();
    let polish = HorizonFitness::new(
        &spec,
        runs,
        0,
        horizon_config(
            o.polish_objective.unwrap_or(o.objective),
            &s.train,
            lag,
            StartSelection::All,
        ),
    )
    .with_solver(solver(o.polish.max(1)))
    .with_filter(if o.polish > 0 {
        RefineFilter::Always
    } else {
        RefineFilter::Never
    });
    let mut by_error: Vec<usize> = (0..result.front.len()).collect();
    by_error.sort_by(|&a, &b| {
        result.front[a]
            .error
            .total_cmp(&result.front[b].error)
            .then(a.cmp(&b))
    });
    let mut members: Vec<Member> = Vec::new();
    let mut tuning = TuneTally::default();
    for (rank, &i) in by_error.iter().enumerate() {
        let f = &result.front[i];
        let model = if rank < o.polish_members {
            let polished = polish.score(&f.model, 0.0).1;
            if o.tune_constants && o.polish > 0 {
                let polished = if o.sqrt_offsets {
                    with_sqrt_offsets(&polished)
                } else {
                    polished
                };
                tuning.tune(&polish, polished, &solver(o.polish))
            } else {
                polished
            }
        } else {
            f.model.clone()
        };
        // The k-step Theil column is printed for every choice rule (20 steps unless chosen
        // by Theil), so the rules can be compared on one front.
        let k = match o.choice {
            Choice::Theil(k) => k,
            Choice::FreeRun => 20,
        };
        members.push(Member {
            complexity: model.complexity(),
            evo_error: f.error,
            train_rms: free_rms(&spec, &model, &s.train),
            val_rms: free_rms(&spec, &model, &s.val),
            val_theil: theil(&spec, &model, &s.val, k),
            test: test_rms(&spec, &model, d),
            model,
        });
    }
    members.sort_by(|a, b| {
        a.complexity
            .cmp(&b.complexity)
            .then(a.evo_error.total_cmp(&b.evo_error))
    });
    let polish_time = t1.elapsed();
    let key = |m: &Member| match o.choice {
        Choice::FreeRun => m.val_rms,
        Choice::Theil(_) => m.val_theil,
    };
    let best = members.iter().map(key).fold(f64::INFINITY, f64::min);
    let chosen = members
        .iter()
        .position(|m| key(m) <= best * (1.0 + o.tol))
        .ok_or("no front member has a finite validation score")?;
    if o.front {
        println!(
            "  {:>4} {:>11} {:>9} {:>9} {:>9} {:>9}  model",
            "c", "evo error", "train", "val", "theil", "test*"
        );
        for (i, m) in members.iter().enumerate() {
            println!(
                "{} {:>4} {:>11.4e} {:>9.4} {:>9.4} {:>9.4} {:>9.4}  {}",
                if i == chosen { '>' } else { ' ' },
                m.complexity,
                m.evo_error,
                m.train_rms,
                m.val_rms,
                m.val_theil,
                m.test,
                m.model.to_infix(&ps)
            );
        }
    }
    let c = &members[chosen];
    let oracle = members.iter().map(|m| m.test).fold(f64::INFINITY, f64::min);
    println!(
        "seed {seed}: test {:.4} V (val {:.4}, train {:.4}, complexity {}), best test in front {oracle:.4}; \
         evolution {:.1} s ({} refined of {} scored), polish {:.1} s",
        c.test,
        c.val_rms,
        c.train_rms,
        c.complexity,
        evolution.as_secs_f64(),
        report.refined,
        report.evaluated,
        polish_time.as_secs_f64()
    );
    println!("  chosen: y = {}", c.model.to_infix(&ps));
    if o.tune_constants {
        println!(
            "  constant tuning: {} members, {} constants, polish cost {:.4e} -> {:.4e} (summed), {:.1} s",
            tuning.members,
            tuning.constants,
            tuning.before,
            tuning.after,
            tuning.time.as_secs_f64()
        );
        for (c, it, term) in &tuning.runs {
            println!("    member with {c} constants: {it} LM iterations, stopped by {term}");
        }
    }
    if ps.constants().is_some() {
        println!(
            "  ephemeral constants: {} in the chosen model; {} of {} front members hold some",
            constant_count(&c.model),
            members
                .iter()
                .filter(|m| constant_count(&m.model) > 0)
                .count(),
            members.len()
        );
    }
    let (unsat, sat, top) = test_breakdown(&spec, &c.model, d);
    println!(
        "  test RMS below saturation {unsat:.4} V, at saturation (y = 10 V) {sat:.4} V, largest ŷ {top:.2} V"
    );
    if !o.refit {
        return Ok((c.test, oracle, c.complexity));
    }
    // The structure stays; its weights are refined by LM on the free run of the whole
    // estimation record (the validation part too).
    let all = run("estimation", &d.u_est, &d.y_est);
    let whole = std::slice::from_ref(&all);
    let refit = HorizonFitness::new(
        &spec,
        whole,
        0,
        horizon_config(Objective::Free, &all, lag, StartSelection::All),
    )
    .with_solver(solver(o.polish.max(1)))
    .with_filter(RefineFilter::Always);
    let (_, refitted) = refit.score(&c.model, 0.0);
    let test = test_rms(&spec, &refitted, d);
    println!(
        "  refit on the whole estimation record: test {test:.4} V (estimation free run {:.4})",
        free_rms(&spec, &refitted, &all)
    );
    Ok((test, oracle, c.complexity))
}

fn main() {
    if let Err(e) = real_main() {
        eprintln!("error: {e}");
        std::process::exit(1);
    }
}

fn real_main() -> Result<(), String> {
    let o = parse_args()?;
    let d = read_data(&o.data)?;
    if o.arx {
        return arx_study(&o, &d);
    }
    println!("settings: {o:?}");
    let (mut tests, mut oracles) = (Vec::new(), Vec::new());
    for &seed in &o.seeds {
        let (t, best, _) = mggp_fit(&o, &d, seed)?;
        tests.push(t);
        oracles.push(best);
    }
    let fmt = |v: &[f64]| {
        v.iter()
            .map(|x| format!("{x:.3}"))
            .collect::<Vec<_>>()
            .join(" ")
    };
    let max = tests.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    println!(
        "SUMMARY test RMS per seed [{}] median {:.3} max {max:.3}; best-in-front [{}]",
        fmt(&tests),
        median(&tests),
        fmt(&oracles)
    );
    Ok(())
}
