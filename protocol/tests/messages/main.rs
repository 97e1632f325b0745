//! The wire messages: their validation rules, and the generated C header and Python layouts
//! against the Rust types, in one test binary.

mod generated_files;
mod validation;
