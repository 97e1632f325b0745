//! What trace.csv and report.json add for the imperfect loop (docs/imperfect-loop.md): the
//! columns of the link and of the sensors, present only when the scenario turns them on (so a
//! run without them writes the trace it always wrote), and the realised figures beside the
//! configured ones.

use bus::{LinkCounters, StateMsg, MAX_ARRIVALS_PER_STEP};
use dfav_report::{LinkReport, NoiseReport, SensorsReport};
use scenario::{Scenario, MEASURED_FIELDS};
use std::collections::{BTreeMap, VecDeque};
use std::io::Write;

/// The extra columns of a run's trace.csv, after `resample_inputs`.
#[derive(Clone, Debug, Default)]
pub struct ImperfectColumns {
    /// `applied_arrival_t,arrivals,start_u_M,start_u_F` (`[link]` on).
    pub link: bool,
    /// `meas_<field>` for these fields (index into MEASURED_FIELDS).
    pub measured: Vec<usize>,
    /// The sensors' delay in steps (for the realised noise).
    pub delay_steps: u64,
}

impl ImperfectColumns {
    pub fn of(s: &Scenario) -> ImperfectColumns {
        ImperfectColumns {
            link: s.link.is_on(),
            measured: if s.sensors.is_on() {
                s.sensors.measured()
            } else {
                vec![]
            },
            delay_steps: s.sensors.delay_steps(s.sim.rate),
        }
    }

    /// The header's tail: "" or ",applied_arrival_t,arrivals,meas_x,...".
    pub fn header(&self) -> String {
        let mut h = String::new();
        if self.link {
            h.push_str(",applied_arrival_t,arrivals,start_u_M,start_u_F");
        }
        for &f in &self.measured {
            h.push_str(",meas_");
            h.push_str(MEASURED_FIELDS[f]);
        }
        h
    }

    /// The row's tail: the link's cells from State k+1 (`next`, what step k applied), the
    /// measurements from State k.
    pub fn write_row(
        &self,
        w: &mut impl Write,
        state: &StateMsg,
        next: Option<&StateMsg>,
    ) -> std::io::Result<()> {
        if self.link {
            match next {
                Some(n) if n.applied_arrival_ns != i64::MIN => {
                    write!(w, ",{},", n.applied_arrival_ns as f64 * 1e-9)?
                }
                _ => write!(w, ",,")?,
            }
            if let Some(n) = next {
                let listed = (n.n_arrivals as usize).min(MAX_ARRIVALS_PER_STEP);
                for (i, a) in n.arrivals[..listed].iter().enumerate() {
                    let sep = if i == 0 { "" } else { ";" };
                    write!(w, "{sep}{}:{}:{}:{}", a.t, a.seq, a.u_m, a.u_f)?;
                }
                if n.n_arrivals as usize > listed {
                    write!(w, ";+{} more", n.n_arrivals as usize - listed)?;
                }
            }
            match next {
                Some(n) => write!(w, ",{},{}", n.start_inputs[0], n.start_inputs[1])?,
                None => write!(w, ",,")?,
            }
        }
        for &f in &self.measured {
            write!(w, ",{}", state.measured[f])?;
        }
        Ok(())
    }
}

/// The realised noise of each measured field: measurement minus the true value of its sample.
#[derive(Clone, Debug, Default)]
pub struct NoiseStats {
    history: VecDeque<[f64; 6]>,
    delay_steps: u64,
    fields: Vec<usize>,
    /// Per field: count, sum, sum of squares of the errors.
    sums: [(u64, f64, f64); 6],
}

impl NoiseStats {
    pub fn new(columns: &ImperfectColumns) -> NoiseStats {
        NoiseStats {
            delay_steps: columns.delay_steps,
            fields: columns.measured.clone(),
            ..NoiseStats::default()
        }
    }

    /// One State k, in order (the sample a seat saw is step k − delay's, the first one's before).
    pub fn absorb(&mut self, s: &StateMsg) {
        if self.fields.is_empty() {
            return;
        }
        if self.history.len() > self.delay_steps as usize {
            self.history.pop_front();
        }
        self.history.push_back(s.pose);
        let sample = self.history[0];
        for &f in &self.fields {
            let e = s.measured[f] - sample[f];
            let (n, sum, sq) = &mut self.sums[f];
            *n += 1;
            *sum += e;
            *sq += e * e;
        }
    }

    /// Each field's realised bias (mean error) and std.
    fn realised(&self, f: usize) -> (u64, f64, f64) {
        let (n, sum, sq) = self.sums[f];
        if n == 0 {
            return (0, f64::NAN, f64::NAN);
        }
        let mean = sum / n as f64;
        let var = if n > 1 {
            ((sq - n as f64 * mean * mean) / (n - 1) as f64).max(0.0)
        } else {
            0.0
        };
        (n, mean, var.sqrt())
    }
}

/// report.json's `link`: the configured link beside what it did (None: the link is off).
pub fn link_report(s: &Scenario, counters: Option<&LinkCounters>) -> Option<LinkReport> {
    if !s.link.is_on() {
        return None;
    }
    let c = counters.copied().unwrap_or_default();
    let applied = c.applied as f64;
    let mean = if c.applied > 0 {
        c.delay_sum_ns as f64 * 1e-9 / applied
    } else {
        f64::NAN
    };
    // The jitter is the delay less the fixed one: its squares are summed exactly in ns².
    let std = if c.applied > 1 {
        let fixed_ns = (s.link.delay * 1e9).round();
        let mean_jitter_ns = c.delay_sum_ns as f64 / applied - fixed_ns;
        ((c.jitter_sq_sum_ns2 / applied - mean_jitter_ns * mean_jitter_ns) * applied
            / (applied - 1.0))
            .max(0.0)
            .sqrt()
            * 1e-9
    } else {
        f64::NAN
    };
    let ratio = |a: u64, b: u64| if b > 0 { a as f64 / b as f64 } else { f64::NAN };
    Some(LinkReport {
        delay_s: s.link.delay,
        jitter: serde_json::to_value(&s.link.jitter).unwrap_or_default(),
        loss: s.link.loss,
        seed: s.link.seed,
        sent: c.sent,
        lost: c.lost,
        overtaken: c.overtaken,
        applied: c.applied,
        realised_loss: ratio(c.lost, c.sent),
        realised_delay_mean_s: mean,
        realised_jitter_std_s: std,
        realised_delay_min_s: if c.applied > 0 {
            c.delay_min_ns as f64 * 1e-9
        } else {
            f64::NAN
        },
        realised_delay_max_s: if c.applied > 0 {
            c.delay_max_ns as f64 * 1e-9
        } else {
            f64::NAN
        },
    })
}

/// report.json's `sensors` (None: the sensors are exact).
pub fn sensors_report(s: &Scenario, noise: &NoiseStats) -> Option<SensorsReport> {
    if !s.sensors.is_on() {
        return None;
    }
    let fields = s.sensors.fields();
    let per_field: BTreeMap<String, NoiseReport> = noise
        .fields
        .iter()
        .map(|&f| {
            let (samples, bias, std) = noise.realised(f);
            (
                MEASURED_FIELDS[f].to_string(),
                NoiseReport {
                    std: fields[f].std,
                    bias: fields[f].bias,
                    quantum: fields[f].quantum,
                    samples,
                    realised_std: std,
                    realised_bias: bias,
                },
            )
        })
        .collect();
    Some(SensorsReport {
        delay_s: s.sensors.delay,
        delay_steps: noise.delay_steps,
        seed: s.sensors.seed,
        fields: per_field,
    })
}
