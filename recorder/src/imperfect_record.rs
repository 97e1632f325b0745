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

#[cfg(test)]
mod tests {
    use super::*;
    use bus::ArrivalMsg;

    fn link_on(delay: f64) -> Scenario {
        let mut s = Scenario::default();
        s.link.delay = delay;
        s
    }

    #[test]
    fn a_perfect_loop_adds_no_column() {
        let c = ImperfectColumns::of(&Scenario::default());
        assert!(!c.link);
        assert!(c.measured.is_empty());
        assert_eq!(c.header(), "");
        let mut w = vec![];
        c.write_row(&mut w, &StateMsg::default(), Some(&StateMsg::default()))
            .unwrap();
        assert!(w.is_empty());
    }

    #[test]
    fn a_sensor_delay_measures_every_field_and_is_rounded_up_to_whole_steps() {
        let mut s = Scenario::default();
        s.sim.rate = 1000.0;
        s.sensors.delay = 0.0025;
        let c = ImperfectColumns::of(&s);
        assert_eq!(c.measured, [0, 1, 2, 3, 4, 5]);
        assert_eq!(c.delay_steps, 3);
        assert_eq!(
            c.header(),
            ",meas_x,meas_z,meas_phi,meas_xd,meas_zd,meas_phid"
        );
    }

    #[test]
    fn the_link_cells_come_from_the_next_state_and_the_measurements_from_this_one() {
        let c = ImperfectColumns {
            link: true,
            measured: vec![0, 2],
            delay_steps: 0,
        };
        assert_eq!(
            c.header(),
            ",applied_arrival_t,arrivals,start_u_M,start_u_F,meas_x,meas_phi"
        );
        let state = StateMsg {
            measured: [1.5, 9.0, -0.25, 9.0, 9.0, 9.0],
            ..Default::default()
        };
        let mut next = StateMsg {
            applied_arrival_ns: 1_500_000,
            n_arrivals: 2,
            start_inputs: [7.5, 0.01],
            ..Default::default()
        };
        next.arrivals[0] = ArrivalMsg {
            t: 0.0012,
            seq: 3,
            u_m: 7.0,
            u_f: 0.02,
        };
        next.arrivals[1] = ArrivalMsg {
            t: 0.0015,
            seq: 4,
            u_m: 7.25,
            u_f: -0.5,
        };
        let row = |next: Option<&StateMsg>| {
            let mut w = vec![];
            c.write_row(&mut w, &state, next).unwrap();
            String::from_utf8(w).unwrap()
        };
        assert_eq!(
            row(Some(&next)),
            ",0.0015,0.0012:3:7:0.02;0.0015:4:7.25:-0.5,7.5,0.01,1.5,-0.25"
        );
        // No Command took effect over the step: its arrival time is empty.
        next.applied_arrival_ns = i64::MIN;
        next.n_arrivals = 0;
        assert_eq!(row(Some(&next)), ",,,7.5,0.01,1.5,-0.25");
        // More arrivals than a State lists: the rest are counted.
        next.n_arrivals = (MAX_ARRIVALS_PER_STEP + 2) as u32;
        let r = row(Some(&next));
        assert!(r.contains(";+2 more,7.5,0.01"), "{r}");
        assert_eq!(r.matches(';').count(), MAX_ARRIVALS_PER_STEP);
        // The last row: nothing after it.
        assert_eq!(row(None), ",,,,,1.5,-0.25");
    }

    #[test]
    fn a_fixed_delay_has_no_jitter_and_the_loss_is_lost_over_sent() {
        let s = link_on(0.002);
        let c = LinkCounters {
            sent: 10,
            lost: 1,
            overtaken: 0,
            applied: 4,
            delay_sum_ns: 4 * 2_000_000,
            delay_min_ns: 2_000_000,
            delay_max_ns: 2_000_000,
            jitter_sq_sum_ns2: 0.0,
        };
        let r = link_report(&s, Some(&c)).unwrap();
        assert_eq!(r.realised_jitter_std_s, 0.0);
        assert_eq!(r.realised_loss, 0.1);
        assert_eq!(r.realised_delay_mean_s, 0.002);
        assert_eq!(r.realised_delay_min_s, 0.002);
        assert_eq!(r.realised_delay_max_s, 0.002);
        assert_eq!((r.sent, r.lost, r.applied), (10, 1, 4));
        assert_eq!(r.delay_s, 0.002);
    }

    #[test]
    fn the_jitter_std_is_the_sample_std_of_the_delay_less_the_fixed_one() {
        // Delays 2, 3 and 4 ms over a fixed 2 ms: jitters 0, 1 and 2 ms, sample std 1 ms.
        let s = link_on(0.002);
        let c = LinkCounters {
            sent: 3,
            applied: 3,
            delay_sum_ns: 9_000_000,
            delay_min_ns: 2_000_000,
            delay_max_ns: 4_000_000,
            jitter_sq_sum_ns2: 5e12,
            ..Default::default()
        };
        let r = link_report(&s, Some(&c)).unwrap();
        assert!((r.realised_jitter_std_s - 1e-3).abs() < 1e-15, "{r:?}");
        assert!((r.realised_delay_mean_s - 3e-3).abs() < 1e-15);
        assert_eq!(r.realised_loss, 0.0);
    }

    #[test]
    fn what_the_link_did_not_do_is_not_a_number_and_an_off_link_has_no_report() {
        assert!(link_report(&Scenario::default(), None).is_none());
        let r = link_report(&link_on(0.001), None).unwrap();
        assert_eq!((r.sent, r.applied), (0, 0));
        for v in [
            r.realised_loss,
            r.realised_delay_mean_s,
            r.realised_jitter_std_s,
            r.realised_delay_min_s,
            r.realised_delay_max_s,
        ] {
            assert!(v.is_nan());
        }
        // One applied Command has a mean but no std.
        let c = LinkCounters {
            sent: 1,
            applied: 1,
            delay_sum_ns: 1_000_000,
            delay_min_ns: 1_000_000,
            delay_max_ns: 1_000_000,
            ..Default::default()
        };
        let r = link_report(&link_on(0.001), Some(&c)).unwrap();
        assert_eq!(r.realised_delay_mean_s, 0.001);
        assert!(r.realised_jitter_std_s.is_nan());
    }

    #[test]
    fn the_realised_noise_is_measured_against_the_delayed_sample() {
        // x measured one step late: the sample of step k is the pose of step k-1 (the first
        // step's own), plus errors 0.1, -0.1, 0.3, 0.1.
        let mut s = Scenario::default();
        s.sim.rate = 100.0;
        s.sensors.delay = 0.01;
        s.sensors.x.std = 0.2;
        s.sensors.x.bias = 0.05;
        let columns = ImperfectColumns {
            measured: vec![0],
            ..ImperfectColumns::of(&s)
        };
        assert_eq!(columns.delay_steps, 1);
        let mut noise = NoiseStats::new(&columns);
        let xs = [1.0, 2.0, 4.0, 8.0];
        let samples = [1.0, 1.0, 2.0, 4.0];
        let errors = [0.1, -0.1, 0.3, 0.1];
        for k in 0..4 {
            let mut st = StateMsg::default();
            st.pose[0] = xs[k];
            st.measured[0] = samples[k] + errors[k];
            noise.absorb(&st);
        }
        let (n, bias, std) = noise.realised(0);
        assert_eq!(n, 4);
        assert!((bias - 0.1).abs() < 1e-12, "{bias}");
        let want_std = (0.08f64 / 3.0).sqrt();
        assert!((std - want_std).abs() < 1e-12, "{std} vs {want_std}");
        let (n, bias, std) = noise.realised(1);
        assert_eq!(n, 0);
        assert!(bias.is_nan() && std.is_nan());

        let r = sensors_report(&s, &noise).unwrap();
        assert_eq!(r.delay_steps, 1);
        assert_eq!(r.fields.keys().collect::<Vec<_>>(), ["x"]);
        let x = &r.fields["x"];
        assert_eq!((x.std, x.bias, x.samples), (0.2, 0.05, 4));
        assert!((x.realised_bias - 0.1).abs() < 1e-12);
        assert!(sensors_report(&Scenario::default(), &noise).is_none());
    }
}
