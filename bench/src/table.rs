//! The table `dfav bench` prints from its JSON result.

use serde_json::Value;

fn fmt(v: &Value, digits: usize) -> String {
    match v.as_f64() {
        Some(x) => format!("{x:.digits$}"),
        None => "-".into(),
    }
}

pub(super) fn print_table(t: &Value) {
    println!();
    println!("cyclictest (same rate, right before the loop):");
    let long_cyc = t["long_run"]["cyclictest"].clone();
    let long_label = format!("{} s", fmt(&t["long_run"]["duration_s"], 0));
    let cycs = t["cyclictest"]
        .as_object()
        .into_iter()
        .flatten()
        .map(|(r, c)| (r.clone(), c))
        .chain((!long_cyc.is_null()).then(|| (format!("1000 ({long_label})"), &long_cyc)));
    for (rate, c) in cycs {
        if c["available"] == true {
            println!(
                "  {rate:>6} Hz  {}, {}  p50 {} us  p99 {} us  p99.9 {} us  max {} us  over one period {} of {}",
                c["policy"].as_str().unwrap_or(""),
                match c["pm_qos"].as_str() {
                    Some(cores) => format!("pm-qos {cores}"),
                    None => "pm-qos off".into(),
                },
                fmt(&c["p50_us"], 0),
                fmt(&c["p99_us"], 0),
                fmt(&c["p99_9_us"], 0),
                fmt(&c["max_us"], 0),
                c["over_one_period"],
                c["count"]
            );
        } else {
            println!(
                "  {rate:>6} Hz  not available: {}",
                c["error"].as_str().unwrap_or("")
            );
        }
    }
    println!();
    println!("realtime closed loop vs raw iceoryx2 chain (3 hops, 3 processes), medians, us:");
    println!(
        "  {:>6} {:<18} {:>9} {:>9} {:>9} {:>9} {:>7} {:>9} {:>9} {:>7} {:>13} {:>13}",
        "rate",
        "wait",
        "floor p50",
        "floor p99",
        "loop p50",
        "loop p99",
        "l/f p99",
        "jitter99",
        "cyclic99",
        "j/c p99",
        "misses l/f/c",
        "late (stalls)"
    );
    let long_row = t["long_run"]["row"].clone();
    let rows = t["realtime"]
        .as_array()
        .into_iter()
        .flatten()
        .chain((!long_row.is_null()).then_some(&long_row));
    for r in rows {
        let mut wait = r["wait"].as_str().unwrap_or("").to_string();
        if r["repeats"] == 1 && r["duration_s"].as_f64().unwrap_or(0.0) >= 60.0 {
            wait = format!("{wait} {} s", fmt(&r["duration_s"], 0));
        }
        println!(
            "  {:>6} {:<18} {:>9} {:>9} {:>9} {:>9} {:>7} {:>9} {:>9} {:>7} {:>13} {:>13}",
            fmt(&r["rate_hz"], 0),
            wait,
            fmt(&r["floor_closed_p50_us"], 1),
            fmt(&r["floor_closed_p99_us"], 1),
            fmt(&r["loop_closed_p50_us"], 1),
            fmt(&r["loop_closed_p99_us"], 1),
            fmt(&r["ratio_loop_over_floor_p99"], 2),
            fmt(&r["period_jitter_p99_us"], 1),
            fmt(&r["cyclictest_p99_us"], 1),
            fmt(&r["ratio_jitter_over_cyclictest_p99"], 2),
            format!(
                "{}/{}/{}",
                fmt(&r["deadline_misses"], 0),
                fmt(&r["floor_deadline_misses"], 0),
                fmt(&r["cyclictest_expected_misses"], 0)
            ),
            format!("{} ({})", fmt(&r["late_steps"], 0), fmt(&r["stalls"], 0)),
        );
    }
    println!("  (misses l/f/c: loop, raw chain, cyclictest's wake-ups later than one period scaled to the loop's steps;");
    println!("   late (stalls): loop steps started over one period late, caught up with real commands, and the stalls they form)");
    let busy: Vec<&Value> = t["realtime"]
        .as_array()
        .into_iter()
        .flatten()
        .filter(|r| r["wait"] == "busy-poll")
        .collect();
    if !busy.is_empty() {
        println!("  busy-poll order (bus::yield_order), steps out of order per run [redraws]:");
        let per_run = |r: &Value, side: &str| {
            let list = |q: &str| {
                r["runs"][format!("{side}_{q}")]
                    .as_array()
                    .cloned()
                    .unwrap_or_default()
            };
            list("steps_out_of_order")
                .iter()
                .zip(list("redraws").iter())
                .map(|(n, d)| format!("{} [{}]", fmt(n, 0), fmt(d, 0)))
                .collect::<Vec<_>>()
                .join(", ")
        };
        for r in busy {
            println!(
                "  {:>6} Hz  loop {}; floor {}",
                fmt(&r["rate_hz"], 0),
                per_run(r, "loop"),
                per_run(r, "floor")
            );
        }
    }
    println!();
    println!("lockstep throughput, steps/s (medians):");
    for l in t["lockstep"].as_array().into_iter().flatten() {
        println!(
            "  {:<18} raw chain {:>8}  full loop {:>8}  (with startup {:>6})  [{}]",
            l["wait"].as_str().unwrap_or(""),
            fmt(&l["floor_steps_per_second"], 0),
            fmt(&l["loop_steps_per_second"], 0),
            fmt(&l["loop_steps_per_second_with_startup"], 0),
            l["setup"].as_str().unwrap_or("")
        );
    }
    println!();
    println!("real-time options (seen in /proc of the loop processes):");
    for (wait, list) in t["options"].as_object().into_iter().flatten() {
        for o in list.as_array().into_iter().flatten() {
            let ok = o["took_effect"] == true;
            println!(
                "  {:<28} {:<36} {}{}",
                wait,
                o["option"].as_str().unwrap_or(""),
                if ok { "took effect" } else { "NOT in effect" },
                if ok {
                    String::new()
                } else {
                    format!(": {}", o["why_not"].as_str().unwrap_or(""))
                }
            );
        }
    }
    println!();
    println!("peak RSS (VmHWM):");
    for p in t["peak_rss"].as_array().into_iter().flatten() {
        println!(
            "  {:<14} {:>7} MB  (limit {} MB, during {})",
            p["process"].as_str().unwrap_or(""),
            fmt(&p["peak_rss_mb"], 1),
            fmt(&p["limit_mb"], 0),
            p["during"].as_str().unwrap_or("")
        );
    }
    println!();
    println!("targets:");
    for g in t["targets"].as_array().into_iter().flatten() {
        let verdict = match g["met"].as_bool() {
            Some(true) => "met    ",
            Some(false) => "NOT met",
            None => "report ",
        };
        println!(
            "  {verdict} {}: {} (limit {})",
            g["target"].as_str().unwrap_or(""),
            fmt(&g["value"], 2),
            fmt(&g["limit"], 2)
        );
    }
}
