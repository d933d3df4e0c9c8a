//! particula's conformance suite (in development).
