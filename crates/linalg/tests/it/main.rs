//! Integration tests of `linalg`: accuracy on ill-conditioned problems against a
//! double-double reference, every SIMD level against a plain transcription of the
//! documented order (bit for bit), and the factorisations against faer (an independent
//! implementation) to rounding.

mod accuracy;
mod levels;
mod oracle;
mod reference;
