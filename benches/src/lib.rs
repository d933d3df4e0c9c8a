//! Shared helpers for particula's benches.
