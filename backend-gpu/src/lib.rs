//! particula's gpu backend (in development).
