//! Integration tests of `linalg`: every SIMD level against a plain transcription of the
//! documented order (bit for bit), and the factorisations against faer (an independent
//! implementation) to rounding.

mod levels;
mod oracle;
mod reference;
