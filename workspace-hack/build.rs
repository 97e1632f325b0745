// No build step: a build script makes cargo resolve this crate's [build-dependencies], the
// features that build scripts and proc macros of both builds share.
fn main() {}
