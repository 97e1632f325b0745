//! What does one heartbeat send cost (loan + send_silent), with subscribers that never read
//! (as a realtime PeerWatch), and with subscribers that read every beat?
use bus::process::Heartbeat;
use bus::{clock, Bus, Role};

fn pct(mut v: Vec<u64>) -> String {
    v.sort_unstable();
    let n = v.len();
    format!(
        "p50 {:.2} us, p90 {:.2}, p99 {:.2}, max {:.2}",
        v[n / 2] as f64 / 1e3,
        v[n * 9 / 10] as f64 / 1e3,
        v[n * 99 / 100] as f64 / 1e3,
        v[n - 1] as f64 / 1e3
    )
}

fn main() {
    let id = format!("beatprobe{}", std::process::id());
    let plant = Bus::join(&id, Role::Plant).expect("joins");
    let sup = Bus::join(&id, Role::Supervisor).expect("joins");
    let mut hb = Heartbeat::new(&plant).expect("hb");
    let readers: Vec<_> = (0..3)
        .map(|_| sup.heartbeat(Role::Plant).unwrap().receiver(64).unwrap())
        .collect();
    let st = plant.state().unwrap().sender().unwrap();
    let st_rx = sup.state().unwrap().receiver(16).unwrap();
    for read in [false, true] {
        let mut beat = vec![];
        let mut state = vec![];
        for k in 0..3000u64 {
            let t0 = clock::now_ns();
            hb.beat(bus::life::RUNNING, k);
            beat.push(clock::now_ns() - t0);
            let t0 = clock::now_ns();
            st.send(&Default::default()).unwrap();
            state.push(clock::now_ns() - t0);
            let _ = st_rx.try_recv();
            if read {
                for r in &readers {
                    while let Ok(Some(_)) = r.try_recv() {}
                }
            }
            std::thread::sleep(std::time::Duration::from_micros(300));
        }
        println!("readers read={read}: heartbeat {}", pct(beat));
        println!("readers read={read}: state send {}", pct(state));
    }
}
