//! No code: this crate's dependencies give the crates that both of dfav's builds compile (the
//! mission's and the gateway's, scripts/build.sh) one set of features, so that the second build
//! reuses the first one's artifacts (Cargo.toml of this crate says how).
