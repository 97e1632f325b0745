//! One wait strategy's setup: CPU placement, SCHED_FIFO, mlockall and PM QoS, and the
//! arguments that give them to the chain nodes and to `dfav run`.

use super::args::BenchOptions;
use super::error::BenchError;
use bus::process::TimingMode;

/// Where each process runs and which real-time options it gets, for one wait strategy.
#[derive(Clone, Debug)]
pub(super) struct Setup {
    /// The strategy measured (`auto` resolved).
    pub(super) wait: String,
    /// `--waits` as given for it (`auto` or the strategy), and why `auto` chose it.
    pub(super) requested: String,
    pub(super) auto_reason: Option<String>,
    /// (plant, supervisor, controller) cores.
    pub(super) cpus: Option<[usize; 3]>,
    pub(super) fifo: Option<i32>,
    pub(super) mlock: bool,
    /// Realtime: the cores kept out of halt (`dfav pm-qos-guard --cpus`: "1", "0,1" or "all").
    pub(super) pm_qos: Option<String>,
    /// Why an option asked for was not used with this strategy.
    pub(super) skipped: Vec<String>,
    /// The raw chain has an observer with the recorder's reads (`--floor-observer`).
    pub(super) observer: bool,
}

impl Setup {
    /// The setup of `wait` (a strategy or `auto`) at `rate` Hz in `mode`.
    pub(super) fn new(
        a: &BenchOptions,
        requested: &str,
        rate: f64,
        mode: TimingMode,
    ) -> Result<Setup, BenchError> {
        let (strategy, auto_reason) = super::auto::resolve(a, requested, rate, mode)?;
        let wait = strategy.name();
        let cpus = match a.placement.as_str() {
            "none" => None,
            // Event wake-ups on one core are a context switch, across cores an IPI through the
            // hypervisor (docs/architecture.md section 8): keep the chain on core 1, the launcher (and its
            // recorder thread) on core 0. Busy-poll too: the three pollers share core 1 and hand
            // it over with sched_yield. (The plant polling alone on core 0 keeps both vCPUs busy,
            // and this VM's hypervisor then deschedules them for 4-8 ms a few times a second:
            // loop p99 439 us against 68 us on one core, docs/performance.md.)
            "auto" => Some([1, 1, 1]),
            fixed => {
                let pin = dfav_run::pin::Pinning::parse(fixed).map_err(|source| {
                    BenchError::Placement {
                        text: fixed.to_string(),
                        source,
                    }
                })?;
                let get = |role: &'static str| {
                    pin.core_of(role).ok_or_else(|| BenchError::PlacementRole {
                        text: fixed.to_string(),
                        role,
                    })
                };
                Some([get("plant")?, get("supervisor")?, get("controller")?])
            }
        };
        let mut skipped = vec![];
        // The rule `dfav run --rt` applies too (busy-poll, wide spins: no SCHED_FIFO).
        let fifo = match dfav_run::wait_choice::fifo_unsuitable(strategy, rate) {
            _ if a.fifo <= 0 => None,
            Some(why) => {
                skipped.push(format!("fifo={}: not used ({why})", a.fifo));
                None
            }
            None => Some(a.fifo),
        };
        Ok(Setup {
            wait,
            requested: requested.to_string(),
            auto_reason,
            cpus,
            fifo,
            mlock: !a.no_mlock,
            pm_qos: a
                .pm_qos
                .guard_cpus(cpus.as_ref().map_or(&[][..], |c| &c[..])),
            skipped,
            observer: a.floor_observer,
        })
    }

    /// The launcher (and its recorder thread) goes to the core the plant does not use.
    pub(super) fn pin_arg(&self) -> Option<String> {
        self.cpus.map(|[p, s, c]| {
            let launcher = Self::launcher_core(p);
            dfav_run::pin::Pinning::of(&[
                ("plant", p),
                ("supervisor", s),
                ("controller", c),
                ("launcher", launcher),
            ])
            .to_string()
        })
    }

    /// The launcher's (and its recorder's) core beside a plant on core `plant`.
    pub(super) fn launcher_core(plant: usize) -> usize {
        if plant == 0 {
            1
        } else {
            0
        }
    }

    pub(super) fn describe(&self) -> String {
        let mut v = vec![self.pin_arg().unwrap_or_else(|| "unpinned".into())];
        if let Some(p) = self.fifo {
            v.push(format!("fifo {p}"));
        }
        if self.mlock {
            v.push("mlock".into());
        }
        if let Some(c) = &self.pm_qos {
            v.push(format!("pm-qos {c}"));
        }
        if self.observer {
            v.push("floor with observer".into());
        }
        v.join(", ")
    }

    pub(super) fn chain_args(&self, role_index: usize) -> Vec<String> {
        let mut v = vec![];
        if let Some(cpus) = self.cpus {
            v.extend(["--cpu".into(), cpus[role_index].to_string()]);
        }
        if let Some(p) = self.fifo {
            v.extend(["--fifo".into(), p.to_string()]);
        }
        if self.mlock {
            v.push("--mlock".into());
        }
        v
    }

    pub(super) fn run_args(&self) -> Vec<String> {
        let mut v = vec![];
        if let Some(pin) = self.pin_arg() {
            v.extend(["--pin".into(), pin]);
        }
        if let Some(p) = self.fifo {
            v.push("--process-arg=--fifo".into());
            v.push(format!("--process-arg={p}"));
        }
        if self.mlock {
            v.push("--process-arg=--mlock".into());
        }
        v.push("--pm-qos".into());
        v.push(self.pm_qos.clone().unwrap_or_else(|| "off".into()));
        v
    }

    /// Hold this setup's PM QoS (realtime measurements only).
    pub(super) fn hold_pm_qos(&self) -> Result<Option<dfav_run::pmqos::Guard>, BenchError> {
        self.pm_qos
            .as_deref()
            .map(dfav_run::pmqos::Guard::start)
            .transpose()
            .map_err(BenchError::PmQos)
    }
}
