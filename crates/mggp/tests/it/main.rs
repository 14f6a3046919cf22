//! The integration tests of `mggp`, one binary (modules beside this file).

mod mggp_engine;
mod mggp_recovery;
mod mggp_util;
mod narx_arx;
mod narx_arx_search;
mod narx_frols;
mod narx_frols_seeds;
mod narx_partners;
mod narx_predict;
mod narx_refine;
mod narx_regressors;
mod narx_residuals;
mod narx_run_weights;
mod narx_scaling;
mod narx_tune;
mod narx_util;
