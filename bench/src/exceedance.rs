//! Exceedance curves of a latency distribution: P(latency >= x) against x, the "latency plot"
//! cyclictest users know (1 - CDF on a log axis), reduced to about 20 points per decade of
//! probability so the bench's JSON stays small. Pure functions, no I/O.

use hdrhistogram::Histogram;

/// Points per decade of exceedance probability.
const PER_DECADE: f64 = 20.0;

/// `[latency_us, P(latency >= latency_us)]`, from P = 1 (the minimum) down to 1/N (the
/// maximum), of a histogram of nanoseconds. Empty for an empty histogram.
pub(crate) fn exceedance_curve(h: &Histogram<u64>) -> Vec<[f64; 2]> {
    let n = h.len();
    if n == 0 {
        return vec![];
    }
    let floor = 1.0 / n as f64;
    let mut points = vec![];
    for k in 0.. {
        let p = 10f64.powf(-(k as f64) / PER_DECADE);
        if p <= floor * (1.0 + 1e-9) {
            break;
        }
        let v = h.value_at_quantile(1.0 - p) as f64 / 1000.0;
        points.push([v, p]);
    }
    points.push([h.max() as f64 / 1000.0, floor]);
    points
}

/// The exceedance curve of one column of a run's latency_histogram.csv (1 µs buckets:
/// `bucket_us,quantity,...`); empty if the column is missing.
pub(crate) fn exceedance_of_csv_column(csv: &str, column: &str) -> Vec<[f64; 2]> {
    let mut lines = csv.lines();
    let Some(index) = lines
        .next()
        .and_then(|header| header.split(',').position(|c| c == column))
    else {
        return vec![];
    };
    let Ok(mut h) = Histogram::<u64>::new_with_bounds(1, 120_000_000_000, 3) else {
        return vec![];
    };
    for line in lines {
        let cells: Vec<&str> = line.split(',').collect();
        let (Some(bucket), Some(count)) = (
            cells.first().and_then(|b| b.parse::<u64>().ok()),
            cells.get(index).and_then(|c| c.parse::<u64>().ok()),
        ) else {
            continue;
        };
        if count > 0 {
            let _ = h.record_n((bucket * 1000).max(1), count);
        }
    }
    exceedance_curve(&h)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_uniform_distribution_has_a_linear_exceedance() {
        let mut h = Histogram::<u64>::new_with_bounds(1, 1_000_000_000, 3).unwrap();
        for us in 1..=1000u64 {
            h.record(us * 1000).unwrap();
        }
        let c = exceedance_curve(&h);
        assert_eq!(c.first().unwrap()[1], 1.0);
        let [max, p_max] = *c.last().unwrap();
        assert!(
            (max - 1000.0).abs() <= 1.0 && p_max == 0.001,
            "{max} {p_max}"
        );
        // P(X >= x) = (1001 - x) / 1000 for x in 1..=1000 µs: at P = 0.1, x is about 900 µs.
        let tenth = c.iter().find(|p| (p[1] - 0.1).abs() < 1e-9).unwrap();
        assert!((tenth[0] - 900.0).abs() <= 2.0, "{tenth:?}");
        // Three decades, 20 points each, and the maximum.
        assert_eq!(c.len(), 61);
        assert!(c
            .windows(2)
            .all(|w| w[0][0] <= w[1][0] && w[0][1] > w[1][1]));
    }

    #[test]
    fn a_csv_column_reads_as_its_histogram() {
        let csv = "bucket_us,closed_loop,period_jitter\n10,3,0\n20,1,5\n";
        let c = exceedance_of_csv_column(csv, "closed_loop");
        assert_eq!(c.first().unwrap(), &[10.0, 1.0]);
        // HdrHistogram reports a bucket's highest equivalent value (3 significant digits).
        let [max, p_max] = *c.last().unwrap();
        assert!(
            (20.0..20.02).contains(&max) && p_max == 0.25,
            "{max} {p_max}"
        );
        assert!(exceedance_of_csv_column(csv, "nothing").is_empty());
        assert!(exceedance_curve(&Histogram::<u64>::new(3).unwrap()).is_empty());
    }
}
