//! The end-to-end tests that need the gateway's build (`scripts/build.sh gateway`): the remote
//! seat over zenoh (dfav-gateway, `dfav attach`), its authentication, the link between two
//! network namespaces, and the C seat library (libdfav_seat, built with the gateway), with the
//! misbehaving seats on both paths. scripts/test.sh runs them once that build is done
//! (`e2e gateway::`), the rest of the suite while it builds (`e2e --skip gateway::`).

/// The venv's Python with the dfav package and zenoh's binding, for the seats over zenoh.
pub fn python() -> std::path::PathBuf {
    crate::common::venv_python("dfav, zenoh")
}

pub mod c_seat;
pub mod misbehaving_seats;
pub mod netns;
pub mod remote_seat;
pub mod seat_auth;
