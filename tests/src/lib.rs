//! (crate scaffold: filled in by its issue)
