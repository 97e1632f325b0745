mod common;
use common::*;

#[test]
#[ignore]
fn explore() {
    let name = std::env::var("SCN").unwrap();
    let sets_s = std::env::var("SETS").unwrap_or_default();
    let sets: Vec<&str> = sets_s.split_whitespace().collect();
    let s = load(&name, &sets);
    let r = run(&s);
    println!("modes {:?}", r.modes);
    for e in &r.plant_events { println!("plant {:?} t={:.6} phi={:.6} phid={:.6} xd={:.6}", e.kind, e.t, e.pose.phi, e.pose.phid, e.pose.xd); }
    for e in &r.sup_events { println!("sup t={:.6} {:?}", e.t, e.kind); }
    let l = &r.last;
    println!("last t={:.4} mode={:?} pose={:?} beta={:.7} theta={:.7} u_m={:.6}", l.t, l.mode, l.pose, l.beta, l.theta, l.u_m);
    let every: usize = std::env::var("EVERY").ok().and_then(|v| v.parse().ok()).unwrap_or(0);
    if every > 0 {
        for (i, smp) in r.samples.iter().enumerate() {
            if i % every == 0 {
                let o = &smp.out;
                println!("t={:.3} m={:?} est={:?} ph={} law={:?} x={:.4} z={:.4} phi={:.4} phid={:.4} um={:.3} uc={:.3} uf={:.3} fx={:.3} fz={:.3} err={:.2e},{:.2e},{:.2e},{:.2e} lh={:.4} sat={}",
                    o.t, o.mode, smp.dec.est_mode, smp.dec.phase, smp.dec.law, o.pose.x, o.pose.z, o.pose.phi, o.pose.phid, o.u_m, smp.act.u_m_cmd, smp.act.u_f, o.f_x, o.f_z,
                    smp.act.err[0], smp.act.err[1], smp.act.err[2], smp.act.err[3], smp.act.lambda_hat, smp.act.sat);
            }
        }
    }
}
