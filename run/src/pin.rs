//! `--pin ROLE=CORE,...` (and `dfav bench --placement`): which process runs on which core. The
//! one parser of the text, its canonical form, and what the placement means for the loop. Pure:
//! the cores a run may use are given by the caller.

use std::fmt;

/// The roles `--pin` places: the three loop processes, the bridge and the launcher itself.
pub const PIN_ROLES: [&str; 5] = [
    "plant",
    "supervisor",
    "controller",
    "viewer-bridge",
    "launcher",
];

/// Each pinned role (one of [`PIN_ROLES`], at most once) and its core, in the order given.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Pinning(Vec<(&'static str, usize)>);

/// Why a `--pin` text is refused (the sentence names the part at fault).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PinError(pub String);

impl fmt::Display for PinError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for PinError {}

impl Pinning {
    /// Parse `role=core,...`.
    pub fn parse(text: &str) -> Result<Pinning, PinError> {
        let mut placed: Vec<(&'static str, usize)> = vec![];
        for item in text.split(',') {
            let Some((role, core)) = item.split_once('=') else {
                return Err(PinError(format!(
                    "`{item}` is not ROLE=CORE (e.g. plant=0,controller=1)"
                )));
            };
            let role = role.trim();
            let Some(role) = PIN_ROLES.iter().copied().find(|r| *r == role) else {
                return Err(PinError(format!(
                    "`{role}` is not a role; the roles are {}",
                    PIN_ROLES.join(", ")
                )));
            };
            if placed.iter().any(|(r, _)| *r == role) {
                return Err(PinError(format!("`{role}` is pinned twice")));
            }
            let core_text = core.trim();
            let Ok(core) = core_text.parse::<usize>() else {
                return Err(PinError(format!(
                    "`{core_text}` (for {role}) is not a core number"
                )));
            };
            placed.push((role, core));
        }
        Ok(Pinning(placed))
    }

    /// The pinning of `roles` (each one of [`PIN_ROLES`]) to their cores, in that order.
    pub fn of(roles: &[(&'static str, usize)]) -> Pinning {
        Pinning(roles.to_vec())
    }

    /// Every core is one of `cores` (the CPUs this run may use).
    pub fn check_cores(&self, cores: &[usize]) -> Result<(), PinError> {
        match self.0.iter().find(|(_, c)| !cores.contains(c)) {
            None => Ok(()),
            Some((role, core)) => Err(PinError(format!(
                "core {core} (for {role}) is not a CPU this run may use (its CPUs: {})",
                cores
                    .iter()
                    .map(usize::to_string)
                    .collect::<Vec<_>>()
                    .join(",")
            ))),
        }
    }

    /// The core `role` is pinned to.
    pub fn core_of(&self, role: &str) -> Option<usize> {
        self.0.iter().find(|(r, _)| *r == role).map(|(_, c)| *c)
    }

    /// Where this puts the plant, the supervisor and the controller.
    pub fn placement(&self) -> LoopPlacement {
        LoopPlacement::of(
            self.core_of("plant"),
            self.core_of("supervisor"),
            self.core_of("controller"),
        )
    }
}

/// `role=core,...`, which [`Pinning::parse`] reads back.
impl fmt::Display for Pinning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, (role, core)) in self.0.iter().enumerate() {
            let sep = if i == 0 { "" } else { "," };
            write!(f, "{sep}{role}={core}")?;
        }
        Ok(())
    }
}

/// Where the plant, the supervisor and the controller are pinned (`--pin`, `--rt`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LoopPlacement {
    /// None of them is pinned.
    Unpinned,
    /// All three on this core.
    OneCore(usize),
    /// Anything else (some unpinned, or on different cores).
    Split,
}

impl LoopPlacement {
    /// The placement of the three loop processes, given each one's pinned core.
    pub fn of(plant: Option<usize>, supervisor: Option<usize>, controller: Option<usize>) -> Self {
        match (plant, supervisor, controller) {
            (None, None, None) => LoopPlacement::Unpinned,
            (Some(p), Some(s), Some(c)) if p == s && s == c => LoopPlacement::OneCore(p),
            _ => LoopPlacement::Split,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_pinning_reads_back_what_it_writes_and_places_the_loop() {
        let p = Pinning::parse("plant=1, supervisor=1,controller=1,launcher=0").unwrap();
        assert_eq!(
            p.to_string(),
            "plant=1,supervisor=1,controller=1,launcher=0"
        );
        assert_eq!(Pinning::parse(&p.to_string()), Ok(p.clone()));
        assert_eq!(
            (p.core_of("launcher"), p.core_of("viewer-bridge")),
            (Some(0), None)
        );
        assert_eq!(p.placement(), LoopPlacement::OneCore(1));
        let split = Pinning::of(&[("plant", 0), ("controller", 1)]);
        assert_eq!(split.placement(), LoopPlacement::Split);
        assert_eq!(p.check_cores(&[0, 1]), Ok(()));
        let e = p.check_cores(&[0]).unwrap_err();
        assert_eq!(
            e.0,
            "core 1 (for plant) is not a CPU this run may use (its CPUs: 0)"
        );
    }

    #[test]
    fn each_refusal_names_the_part_at_fault() {
        for (bad, says) in [
            (
                "plnt=1",
                "`plnt` is not a role; the roles are plant, supervisor",
            ),
            ("plant=x", "`x` (for plant) is not a core number"),
            ("plant", "`plant` is not ROLE=CORE"),
            ("plant=0,plant=1", "`plant` is pinned twice"),
            ("", "`` is not ROLE=CORE"),
        ] {
            let e = Pinning::parse(bad).unwrap_err();
            assert!(e.0.contains(says), "{bad}: {e}");
        }
    }
}
