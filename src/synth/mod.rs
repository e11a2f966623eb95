//! Synthetic renders.
