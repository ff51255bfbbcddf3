//! models: the seed paper's models (and more) as `.servo` files, compiled through the
//! `servo_model!` macro on top of `servo-runtime`.
//!
//! Not implemented yet: see issue 3. This crate currently contains no models.
