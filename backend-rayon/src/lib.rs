//! particula's rayon backend (in development).
