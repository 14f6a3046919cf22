//! Linear models over a specification's lagged terms: the default partners of coupled
//! identification ([`linear_model`]) and the linear individuals of the initial population
//! ([`linear_individuals`]).

use gp_core::{Symbol, Tree};

use crate::model::Model;
use crate::narx::data::{NarxRun, Regressors};
use crate::narx::error::NarxError;
use crate::narx::spec::{NarxSpec, Term};
use crate::weights::least_squares;

/// The linear model of output `output` over `spec`: one gene per lagged input and output
/// term (run constants left out), bias and weights by one-step least squares on `runs`. It is
/// the default partner of coupled identification, an ARX model with the specification's lags.
///
/// # Errors
/// Runs that do not fit the specification or are too short for its lags.
///
/// # Examples
/// ```
/// use mggp::narx::identify::linear_model;
/// use mggp::narx::{Channel, Coupling, NarxRun, NarxSpec};
/// let spec = NarxSpec::new(vec![Channel::new("u", [1])], vec![Channel::new("y", 1..=2)],
///                          vec![], Coupling::Uncoupled).unwrap();
/// let u: Vec<f64> = (0..100).map(|k| ((k * 7 % 5) as f64) - 2.0).collect();
/// let mut y = vec![0.0; 100];
/// for k in 2..100 { y[k] = 1.2 * y[k - 1] - 0.5 * y[k - 2] + 0.4 * u[k - 1] + 0.1; }
/// let runs = [NarxRun { name: "r".into(), inputs: vec![u], outputs: vec![y], constants: vec![] }];
/// let m = linear_model(&spec, &runs, 0).unwrap();
/// assert_eq!(m.genes().len(), 3);
/// assert!((m.bias() - 0.1).abs() < 1e-9 && (m.weights()[0] - 0.4).abs() < 1e-9);
/// ```
pub fn linear_model(spec: &NarxSpec, runs: &[NarxRun], output: usize) -> Result<Model, NarxError> {
    let regressors = Regressors::build(spec, output, runs)?;
    let layout = spec.regressors(output);
    let vars: Vec<usize> = (0..layout.len())
        .filter(|&v| !matches!(layout.terms()[v], Term::Constant { .. }))
        .collect();
    let cols: Vec<&[f64]> = vars
        .iter()
        .map(|&v| regressors.columns()[v].as_slice())
        .collect();
    let fit = least_squares(&cols, regressors.target());
    let genes = vars
        .iter()
        .map(|&v| Tree::leaf(Symbol::Var(v as u16)))
        .collect();
    Ok(Model::new(genes, fit.bias, fit.weights))
}

/// Linear individuals for output `output`'s model: genes that are single lagged terms, at
/// most `max_genes` of them. The first holds the output's own lags, then the input lags;
/// with a coupled specification a second holds the own lags, the other outputs' lags, then
/// the input lags. Put into the initial population, they give the evolution an ARX-like
/// floor.
///
/// # Errors
/// An output index out of range.
///
/// # Examples
/// ```
/// use mggp::narx::identify::linear_individuals;
/// use mggp::narx::{Channel, Coupling, NarxSpec};
/// let spec = NarxSpec::new(vec![Channel::new("u", 1..=2)],
///                          vec![Channel::new("x", 1..=2), Channel::new("a", 1..=2)],
///                          vec![], Coupling::Coupled).unwrap();
/// let seeds = linear_individuals(&spec, 1, 8).unwrap();
/// assert_eq!(seeds.len(), 2);
/// assert_eq!(seeds[0].len(), 2 + 2); // a(k-1..2), u(k-1..2)
/// assert_eq!(seeds[1].len(), 6);
/// ```
pub fn linear_individuals(
    spec: &NarxSpec,
    output: usize,
    max_genes: usize,
) -> Result<Vec<Vec<Tree>>, NarxError> {
    if output >= spec.outputs().len() {
        return Err(NarxError::InvalidSpec {
            reason: format!(
                "output {output} does not exist, the specification has {} output(s)",
                spec.outputs().len()
            ),
        });
    }
    let layout = spec.regressors(output);
    let pick = |take: &dyn Fn(Term) -> bool| -> Vec<usize> {
        (0..layout.len())
            .filter(|&v| take(layout.terms()[v]))
            .collect()
    };
    let own = pick(&|t| matches!(t, Term::Output { channel, .. } if channel == output));
    let other = pick(&|t| matches!(t, Term::Output { channel, .. } if channel != output));
    let inputs = pick(&|t| matches!(t, Term::Input { .. }));
    let leaves = |vars: Vec<usize>| -> Vec<Tree> {
        vars.into_iter()
            .take(max_genes)
            .map(|v| Tree::leaf(Symbol::Var(v as u16)))
            .collect()
    };
    let mut seeds = vec![leaves([own.clone(), inputs.clone()].concat())];
    if !other.is_empty() {
        seeds.push(leaves([own, other, inputs].concat()));
    }
    seeds.retain(|s| !s.is_empty());
    Ok(seeds)
}
