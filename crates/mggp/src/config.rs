//! The run configuration: plain serde data ([`MggpConfig`]) checked once into the form the
//! engine runs on ([`CheckedConfig`]).

use gp_core::Limits;
use serde::{Deserialize, Serialize};

use crate::error::MggpError;
use crate::local_search::LocalSearch;

/// Largest population [`MggpConfig::validate`] accepts.
pub const MAX_POPULATION: usize = 1_000_000;
/// Largest number of generations [`MggpConfig::validate`] accepts.
pub const MAX_GENERATIONS: usize = 1_000_000;
/// Largest number of genes of an individual [`MggpConfig::validate`] accepts.
pub const MAX_GENES: usize = 1024;
/// Largest node count of a gene [`MggpConfig::validate`] accepts.
pub const MAX_GENE_SIZE: usize = 100_000;
/// Largest gene depth [`MggpConfig::validate`] accepts.
pub const MAX_DEPTH: usize = 1000;

/// How the complexity objective is measured.
///
/// Written `"nodes"` / `"expressional"` (the capitalised names are read too).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ComplexityMeasure {
    /// Total node count of the genes (the paper's objective).
    #[default]
    #[serde(alias = "Nodes")]
    Nodes,
    /// Expressional complexity: the sum of the node counts of every subtree of every gene
    /// (see [`crate::Model::expressional_complexity`]).
    #[serde(alias = "Expressional")]
    Expressional,
}

/// Settings of an MGGP run. Defaults follow Table 2 of the paper where it gives a value.
///
/// The variation probabilities are relative to each other: each offspring is made by one
/// event drawn with probabilities `high_level_crossover`, `mutation`, `gene_addition`,
/// `gene_deletion`, `reproduction`, and low-level crossover for the rest
/// (`1 − their sum`, 0.66 by default, as in the paper).
///
/// # Examples
/// ```
/// use mggp::MggpConfig;
/// let config = MggpConfig { generations: 20, seed: 7, ..MggpConfig::default() };
/// let checked = config.validate().unwrap();
/// assert!((checked.low_level_crossover() - 0.66).abs() < 1e-12);
/// let bad = MggpConfig { mutation: 0.9, ..MggpConfig::default() };
/// assert!(bad.validate().is_err()); // 0.2 + 0.9 > 1
/// ```
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MggpConfig {
    /// Individuals per generation (paper: 200).
    pub population_size: usize,
    /// Generations after the initial population (paper: 100).
    pub generations: usize,
    /// Largest number of genes of an individual (paper: 8).
    pub max_genes: usize,
    /// Depth limit of the PTC2 initialisation (paper: 5; a lone terminal has depth 1).
    pub init_max_depth: usize,
    /// Largest PTC2 target size at initialisation (drawn uniformly in `1..=init_max_size`).
    pub init_max_size: usize,
    /// Depth limit of every gene of an offspring.
    pub max_depth: usize,
    /// Node limit of every gene of an offspring.
    pub max_gene_size: usize,
    /// Tournament size on NSGA-II rank then crowding (paper: 8).
    pub tournament_size: usize,
    /// Share of the parents chosen by ε-lexicase selection over the per-case errors the
    /// fitness reports ([`crate::fitness::Evaluation::cases`]) instead of by tournament; the
    /// rest, and every parent of a generation whose individuals report no cases, by
    /// tournament. Default 0: the paper's tournaments only.
    pub lexicase: f64,
    /// Probability of high-level crossover: genes are exchanged between two parents
    /// (paper: 0.2).
    pub high_level_crossover: f64,
    /// Probability of subtree mutation of one gene (paper: 0.14).
    pub mutation: f64,
    /// Probability of appending a fresh random gene (when below `max_genes`).
    pub gene_addition: f64,
    /// Probability of deleting a random gene (when above one gene).
    pub gene_deletion: f64,
    /// Probability of copying the parent unchanged.
    pub reproduction: f64,
    /// Probability of a lag expansion: one variable replaced by a filter of its group (the
    /// lags of its channel) with coefficients for the local search
    /// ([`crate::variation::lag_expansion`]). Default 0.
    pub lag_expansion: f64,
    /// The complexity objective.
    pub complexity: ComplexityMeasure,
    /// Master seed of every random stream of the run (default 1, the command lines' too).
    pub seed: u64,
    /// The coefficient local search of every new individual's constants
    /// ([`LocalSearch`]; off by default).
    pub local_search: LocalSearch,
    /// Bytes the gene output columns may take at most (default
    /// [`DEFAULT_GENE_COLUMN_BUDGET`], 1 GiB). While the worst case, every gene of the
    /// parents and the offspring a distinct column of the whole record
    /// (`2 · population_size · max_genes · rows · 8` bytes), fits, the engine keeps each gene's
    /// column for the run and evaluates only the genes no individual holds yet; beyond it, the
    /// genes are evaluated block by block of rows, every generation, and least squares
    /// accumulates the blocks, so memory does not grow with the record. The results are the
    /// same bits either way: only time and memory differ.
    pub gene_column_budget: usize,
    /// The population's split into islands with migration ([`Islands`]; one island, the
    /// paper's panmictic population, by default).
    pub islands: Islands,
}

/// Deterministic islands: the population is split into `count` islands of (nearly) equal
/// size, each with its own tournaments and its own NSGA-II environmental selection, and every
/// `interval` generations each island sends copies of its `migrants` most accurate
/// individuals to the next island of a ring, where they replace the last by the crowded
/// order (never the members that island sends itself). Offspring are still evaluated together, so the per-generation budgets of a fitness
/// (such as the LM refinements of `mggp::narx`) stay those of the whole population.
///
/// Why: in one panmictic population the front's few accurate structures take over the
/// tournaments within tens of generations, and seeds end far apart because each run commits
/// early to one family of structures. Islands keep several families alive and exchange their
/// best (the scheme of PySR's populations; Whitley et al., "The island model genetic
/// algorithm", 1999).
///
/// # Examples
/// ```
/// use mggp::{Islands, MggpConfig};
/// let config = MggpConfig {
///     islands: Islands { count: 4, interval: 10, migrants: 2 },
///     ..MggpConfig::default()
/// };
/// assert!(config.validate().is_ok());
/// assert_eq!(config.islands.sizes(200), vec![50; 4]);
/// let bad = MggpConfig { islands: Islands { count: 150, ..Islands::default() }, ..MggpConfig::default() };
/// assert!(bad.validate().is_err()); // islands of fewer than 2 individuals
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Islands {
    /// Number of islands (1: no islands).
    pub count: usize,
    /// Generations between migrations (0: the islands never exchange individuals).
    pub interval: usize,
    /// Individuals each island sends at a migration; at most half the smallest island (an
    /// island keeps the members it sends, and the newcomers replace others).
    pub migrants: usize,
}

impl Default for Islands {
    fn default() -> Self {
        Islands {
            count: 1,
            interval: 10,
            migrants: 2,
        }
    }
}

impl Islands {
    /// The sizes of the islands of a population of `population` individuals: as equal as
    /// they can be, the larger first.
    pub fn sizes(&self, population: usize) -> Vec<usize> {
        let k = self.count.max(1);
        (0..k)
            .map(|j| population / k + usize::from(j < population % k))
            .collect()
    }

    /// Whether the islands exchange individuals after generation `generation`.
    pub fn migrates_after(&self, generation: usize) -> bool {
        self.count > 1
            && self.interval > 0
            && self.migrants > 0
            && generation.is_multiple_of(self.interval)
    }
}

/// Default of [`MggpConfig::gene_column_budget`]: 1 GiB, which keeps the columns of a
/// default run (population 200, 8 genes) up to about 40,000 rows — every crane data set of
/// the paper's size and Cascaded Tanks — and evaluates longer records block by block.
pub const DEFAULT_GENE_COLUMN_BUDGET: usize = 1 << 30;

impl Default for MggpConfig {
    fn default() -> Self {
        MggpConfig {
            population_size: 200,
            generations: 100,
            max_genes: 8,
            init_max_depth: 5,
            init_max_size: 15,
            max_depth: 7,
            max_gene_size: 31,
            tournament_size: 8,
            lexicase: 0.0,
            high_level_crossover: 0.2,
            mutation: 0.14,
            gene_addition: 0.0,
            gene_deletion: 0.0,
            reproduction: 0.0,
            lag_expansion: 0.0,
            complexity: ComplexityMeasure::Nodes,
            seed: 1,
            local_search: LocalSearch::default(),
            gene_column_budget: DEFAULT_GENE_COLUMN_BUDGET,
            islands: Islands::default(),
        }
    }
}

/// A validated [`MggpConfig`], the only form the engine accepts.
#[derive(Clone, Debug, PartialEq)]
pub struct CheckedConfig {
    config: MggpConfig,
    low_level: f64,
}

impl CheckedConfig {
    /// The settings.
    pub fn config(&self) -> &MggpConfig {
        &self.config
    }

    /// Probability of low-level (subtree) crossover: what the other events leave.
    pub fn low_level_crossover(&self) -> f64 {
        self.low_level
    }

    /// Whether a run on `rows` training rows keeps every gene's output column
    /// ([`MggpConfig::gene_column_budget`]) rather than evaluating genes block by block.
    ///
    /// # Examples
    /// ```
    /// use mggp::MggpConfig;
    /// let checked = MggpConfig::default().validate().unwrap();
    /// assert!(checked.keeps_gene_columns(24_000));
    /// assert!(!checked.keeps_gene_columns(1_000_000));
    /// ```
    pub fn keeps_gene_columns(&self, rows: usize) -> bool {
        let c = &self.config;
        let bytes = (2 * c.population_size as u128)
            * c.max_genes as u128
            * rows as u128
            * std::mem::size_of::<f64>() as u128;
        bytes <= c.gene_column_budget as u128
    }

    /// The size and depth limits of offspring genes.
    pub fn limits(&self) -> Limits {
        Limits {
            max_depth: self.config.max_depth,
            max_size: self.config.max_gene_size,
        }
    }
}

impl MggpConfig {
    /// Checks every field and returns the form the engine runs on.
    ///
    /// # Errors
    /// [`MggpError::InvalidConfig`] naming the first bad field: sizes must be positive,
    /// `init_max_depth <= max_depth`, `init_max_size <= max_gene_size`, probabilities finite
    /// in `[0, 1]` with a sum of at most 1.
    pub fn validate(&self) -> Result<CheckedConfig, MggpError> {
        let c = self;
        let bad = |field: &'static str, value: String, expected: &'static str| {
            Err(MggpError::InvalidConfig {
                field,
                value,
                expected,
            })
        };
        if c.population_size < 2 {
            return bad(
                "population_size",
                c.population_size.to_string(),
                "at least 2",
            );
        }
        // Documented upper limits: beyond them a run would exhaust memory or time long
        // before it finished (a population of 2^64 − 1 overflowed a capacity).
        for (field, v, limit, expected) in [
            (
                "population_size",
                c.population_size,
                MAX_POPULATION,
                "at most 1000000",
            ),
            (
                "generations",
                c.generations,
                MAX_GENERATIONS,
                "at most 1000000",
            ),
            ("max_genes", c.max_genes, MAX_GENES, "at most 1024"),
            (
                "max_gene_size",
                c.max_gene_size,
                MAX_GENE_SIZE,
                "at most 100000",
            ),
            ("max_depth", c.max_depth, MAX_DEPTH, "at most 1000"),
            (
                "tournament_size",
                c.tournament_size,
                MAX_POPULATION,
                "at most 1000000",
            ),
        ] {
            if v > limit {
                return bad(field, v.to_string(), expected);
            }
        }
        if !c.local_search.is_off() && c.local_search.max_rows == 0 {
            return bad(
                "local_search.max_rows",
                "0".into(),
                "at least 1 when the local search is on",
            );
        }
        for (field, v) in [
            ("max_genes", c.max_genes),
            ("init_max_depth", c.init_max_depth),
            ("init_max_size", c.init_max_size),
            ("tournament_size", c.tournament_size),
        ] {
            if v == 0 {
                return bad(field, v.to_string(), "at least 1");
            }
        }
        if c.islands.count == 0 || c.islands.count > c.population_size / 2 {
            return bad(
                "islands.count",
                c.islands.count.to_string(),
                "in 1..=population_size/2 (islands of at least 2 individuals)",
            );
        }
        let smallest = c.population_size / c.islands.count;
        if c.islands.count > 1 && 2 * c.islands.migrants > smallest {
            return bad(
                "islands.migrants",
                c.islands.migrants.to_string(),
                "at most half the individuals of the smallest island",
            );
        }
        if c.max_depth < c.init_max_depth {
            return bad(
                "max_depth",
                c.max_depth.to_string(),
                "at least init_max_depth",
            );
        }
        if c.max_gene_size < c.init_max_size {
            return bad(
                "max_gene_size",
                c.max_gene_size.to_string(),
                "at least init_max_size",
            );
        }
        let probs = [
            ("high_level_crossover", c.high_level_crossover),
            ("mutation", c.mutation),
            ("gene_addition", c.gene_addition),
            ("gene_deletion", c.gene_deletion),
            ("reproduction", c.reproduction),
            ("lag_expansion", c.lag_expansion),
        ];
        for (field, p) in probs {
            if !(p.is_finite() && (0.0..=1.0).contains(&p)) {
                return bad(field, p.to_string(), "a probability in [0, 1]");
            }
        }
        if !(c.lexicase.is_finite() && (0.0..=1.0).contains(&c.lexicase)) {
            return bad("lexicase", c.lexicase.to_string(), "a share in [0, 1]");
        }
        let sum: f64 = probs.iter().map(|(_, p)| p).sum();
        // A little slack for decimal sums like 0.2 + 0.14 + 0.66.
        if sum > 1.0 + 1e-12 {
            return bad(
                "mutation",
                format!("{} (variation probabilities sum to {sum})", c.mutation),
                "probabilities that sum to at most 1",
            );
        }
        Ok(CheckedConfig {
            config: c.clone(),
            low_level: (1.0 - sum).max(0.0),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn field_of(c: MggpConfig) -> &'static str {
        match c.validate().unwrap_err() {
            MggpError::InvalidConfig { field, .. } => field,
            e => panic!("unexpected {e:?}"),
        }
    }

    #[test]
    fn defaults_are_the_papers() {
        let c = MggpConfig::default();
        assert_eq!(
            (c.population_size, c.generations, c.max_genes),
            (200, 100, 8)
        );
        assert_eq!((c.init_max_depth, c.tournament_size), (5, 8));
        let checked = c.validate().unwrap();
        assert!((checked.low_level_crossover() - 0.66).abs() < 1e-12);
    }

    #[test]
    fn bad_fields_are_named() {
        let d = MggpConfig::default;
        assert_eq!(
            field_of(MggpConfig {
                population_size: 1,
                ..d()
            }),
            "population_size"
        );
        assert_eq!(
            field_of(MggpConfig {
                max_genes: 0,
                ..d()
            }),
            "max_genes"
        );
        assert_eq!(
            field_of(MggpConfig {
                max_depth: 3,
                ..d()
            }),
            "max_depth"
        );
        assert_eq!(
            field_of(MggpConfig {
                max_gene_size: 3,
                ..d()
            }),
            "max_gene_size"
        );
        assert_eq!(
            field_of(MggpConfig {
                mutation: f64::NAN,
                ..d()
            }),
            "mutation"
        );
        assert_eq!(
            field_of(MggpConfig {
                reproduction: -0.1,
                ..d()
            }),
            "reproduction"
        );
        assert_eq!(
            field_of(MggpConfig {
                mutation: 0.85,
                ..d()
            }),
            "mutation"
        );
    }

    #[test]
    fn serde_fills_defaults_and_rejects_unknown_fields() {
        let c: MggpConfig = serde_json::from_str(r#"{"generations": 5, "seed": 3}"#).unwrap();
        assert_eq!(c.generations, 5);
        assert_eq!(c.population_size, 200);
        assert!(serde_json::from_str::<MggpConfig>(r#"{"generation": 5}"#).is_err());
    }
}
