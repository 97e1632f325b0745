//! How late does a timed wait on a bus receiver return when nothing arrives? (The bus waits with
//! select(2); iceoryx2's own Listener::timed_wait used SO_RCVTIMEO, which returned ~8 ms late for
//! a 50 us timeout on a 250 Hz kernel.) `cargo run --release -p bus --example wait_probe`
use bus::{clock, Bus, Role, WaitStrategy};

fn main() {
    let bus =
        Bus::join(&format!("waitprobe{}", std::process::id()), Role::Plant).expect("joins the bus");
    let rx = bus
        .command()
        .and_then(|t| t.receiver(4))
        .expect("a receiver");
    for us in [50u64, 200, 500, 900, 2000] {
        let mut over: Vec<u64> = (0..50)
            .map(|_| {
                let t0 = clock::now_ns();
                let _ = rx.recv_until(t0 + us * 1000, WaitStrategy::Event);
                (clock::now_ns() - t0).saturating_sub(us * 1000) / 1000
            })
            .collect();
        over.sort_unstable();
        println!(
            "timeout {us:>5} us: late by p50 {} us, p90 {} us, max {} us",
            over[25], over[45], over[49]
        );
    }
}
