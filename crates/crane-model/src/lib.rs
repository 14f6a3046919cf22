//! # crane-model
//!
//! Everything that produces or reads overhead-crane data, independent of the identification
//! crates:
//!
//! * [`Plant`]: the planar crane of the paper's §3.1 (eqs. 7–9, Table 1), integrated by an
//!   adaptive Dormand–Prince 8(5,3) method ([`Integrator`]; 5(4) on request) with exact
//!   sample hits and a zero-order-hold input; optional input saturation and track end stops.
//! * [`excitation`]: band-limited Gaussian noise, PRBS, multisine, step sequences.
//! * [`Run`] and [`DataSet`]: the sampled experiments and their on-disk format.
//! * [`paper`]: the paper's simulation and stand data sets, regenerated from a seed.
//! * [`stand`]: the lab stand's log adapter and an emulator writing such logs.
//!
//! ```
//! use crane_model::{CraneParams, Plant};
//!
//! let plant = Plant::new(CraneParams::table1(0.9, 10.0))?;
//! let run = plant.simulate_run("push", &[50.0; 100], 0.1)?;
//! assert_eq!(run.x.len(), 100);
//! # Ok::<(), crane_model::Error>(())
//! ```
#![deny(missing_docs)]

mod dataset;
mod error;
pub mod excitation;
mod integrate;
pub mod paper;
mod plant;
mod run;
pub mod stand;

pub use dataset::{DataSet, Entry, Role};
pub use error::{Error, MAX_QUOTED_CHARS, Problem, Result};
pub use integrate::{Integrator, Stats, Tolerance};
pub use plant::{CraneParams, EndStops, Plant, State, Trajectory};
pub use run::{
    DATASET_FORMAT, MANIFEST, MAX_MAGNITUDE, MAX_SAMPLES, RUN_FORMAT, Run, write_atomic,
};
