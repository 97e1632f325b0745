//! Golden numbers of docs/model.md sections 4 and 7 that need no controller, and structural checks
//! (impact-map conservation, P = C as J → 0, reactions vs Newton–Euler).

use crate::dynamics::{ff_accel, resultant_forces, ContactModel, GroundCoords, WallCoords};
use crate::equilibria::*;
use crate::impact::*;
use crate::params::{Params, Variant};
use crate::signals::Pose;
use crate::thresholds::*;

fn close(what: &str, got: f64, want: f64, tol: f64) {
    println!(
        "{what:<18} want {want:>14.9} got {got:>14.9} diff {:+.2e}",
        got - want
    );
    assert!(
        (got - want).abs() <= tol,
        "{what}: got {got:.9}, want {want:.9} (diff {:.3e} > {tol:.1e})",
        got - want
    );
}

#[test]
fn geometry_foot_and_bumper() {
    let p = Params::default();
    let f = p.foot_geom();
    close("l", f.l, 0.212603, 1e-6);
    close("gamma", f.gamma, 0.851966, 1e-6);
    close("d_l", f.d_l, 0.152315, 1e-6);
    close("gamma_F", f.gamma_F, 0.404892, 1e-6);
    close("phi_L", limit_angle(&f), 0.718830, 1e-6);
    let b = p.bumper_geom();
    close("l'", b.l, 0.157877, 1e-6);
    close("gamma'", b.gamma, 0.191184, 1e-6);
    close("d_l'", b.d_l, 0.170074, 1e-6);
    close("gamma_F'", b.gamma_F, -0.424194, 1e-6);
    // d_l cos γ_F = l cos γ, d_l sin γ_F = l sin γ − d (section 1).
    for g in [f, b] {
        close("cos", g.d_l * g.gamma_F.cos(), g.l * g.gamma.cos(), 1e-15);
        close(
            "sin",
            g.d_l * g.gamma_F.sin(),
            g.l * g.gamma.sin() - p.d,
            1e-15,
        );
    }
}

#[test]
fn derived_numbers_section_4() {
    let p = Params::default();
    let f = p.foot_geom();
    close("mg", p.weight(), 7.848, 1e-12);
    close("u_tn(0.25,0)", u_tn(&p, &f, 0.25, 0.0), 5.3850, 5e-5);
    close("u_to(0.25,0)", u_to(&p, 0.25, 0.0), 8.0998, 5e-5);
    let uf = optimal_takeoff_flap(&p);
    close("u_tn(0.25,-uF)", u_tn(&p, &f, 0.25, uf), 5.6834, 5e-5);
    close("u_to(0.25,-uF)", u_to(&p, 0.25, uf), 7.8541, 5e-5);
    let u_star = p.u_M_max.min(1.3 * u_to(&p, 0.25, uf));
    close("u_M*", u_star, 10.2104, 5e-5);
    let eq = wall_equilibrium(&p, &p.bumper_geom(), 0.05);
    close("u_M hat", eq.u_m, 7.8697, 5e-5);
    close("u_F hat", eq.u_f, 0.08638, 5e-6);
    close("F_X hat", eq.f_x, 0.63095, 5e-6);
    close(
        "rho_wall",
        ContactModel::bumper(&p, Variant::C).rho(),
        0.301,
        5e-4,
    );
    close(
        "rho_foot",
        ContactModel::foot(&p, Variant::C).rho(),
        0.166,
        5e-4,
    );
    assert_eq!(ContactModel::bumper(&p, Variant::P).rho(), 0.0);
    let (_, a1min) = p.bumper_geom().min_a1(20000);
    close("min a1", a1min, 0.0196, 5e-5);
    close(
        "phi_hat max",
        flap_limited_max_phi(&p, &p.bumper_geom()),
        0.127,
        5e-4,
    );
    let thr = f1_threshold_paper(&p.bumper_geom(), 0.05, p.g);
    assert!(
        (70.0..80.0).contains(&thr),
        "F1 threshold {thr} should be ~75"
    );
}

#[test]
fn limit_angular_velocity_golden() {
    let p = Params::default();
    let want_p = [4.778430, 3.484921, 2.156592, 0.806716];
    let want_c = [4.425365, 3.227430, 1.997248, 0.747110];
    for (i, phi) in [0.0, 0.2, 0.4, 0.6].into_iter().enumerate() {
        let cp = ContactModel::foot(&p, Variant::P);
        let cc = ContactModel::foot(&p, Variant::C);
        close("LAV-P", limit_angular_velocity(&cp, phi), want_p[i], 1e-6);
        close("LAV-C", limit_angular_velocity(&cc, phi), want_c[i], 1e-6);
    }
    let cp = ContactModel::foot(&p, Variant::P);
    close(
        "eig P",
        limit_eigenvalue(&cp),
        (p.g / cp.geom.l).sqrt(),
        1e-12,
    );
    assert_eq!(limit_angular_velocity(&cp, 0.8), 0.0);
}

#[test]
fn thresholds_match_dynamics() {
    let p = Params::default();
    let c = ContactModel::foot(&p, Variant::C);
    for &(phi, uf) in &[(0.25, 0.0), (0.25, -0.35), (0.1, 0.2)] {
        let tn = u_tn(&p, &c.geom, phi, uf);
        close("phidd at u_tn", c.pinned_phi_dd(phi, tn, uf), 0.0, 1e-12);
        let to = u_to(&p, phi, uf);
        close(
            "F_Z at u_to",
            resultant_forces(&p, phi, to, uf).1,
            0.0,
            1e-12,
        );
        assert!(tn < p.weight() && p.weight() < to || uf != 0.0);
    }
}

#[test]
fn wall_equilibrium_is_a_rest_point_of_7_with_n_equal_f_x_hat() {
    let p = Params::default();
    for variant in [Variant::P, Variant::C] {
        let c = ContactModel::bumper(&p, variant);
        for phi in [0.02, 0.05, 0.1] {
            let eq = wall_equilibrium(&p, &c.geom, phi);
            let w = WallCoords {
                beta: 1.0,
                theta: c.geom.theta(phi),
                betad: 0.0,
                thetad: 0.0,
            };
            let (bdd, tdd) = c.wall_accel(&w, eq.u_m, eq.u_f);
            close("beta dd", bdd, 0.0, 1e-12);
            close("theta dd", tdd, 0.0, 1e-10);
            close("N", c.wall_reaction(&w, eq.u_m, eq.u_f), eq.f_x, 1e-12);
            close(
                "F_X",
                resultant_forces(&p, phi, eq.u_m, eq.u_f).0,
                eq.f_x,
                1e-12,
            );
            assert!(eq.f_x > 0.0);
        }
    }
}

#[test]
fn a2_closed_form_and_16_matches_allocation() {
    let p = Params::default();
    for variant in [Variant::P, Variant::C] {
        let c = ContactModel::bumper(&p, variant);
        let g = c.geom;
        for &(phi, f1, f2) in &[(0.05, -8.6, 11.2), (0.1, 3.0, 9.0), (0.3, -1.0, 12.0)] {
            let theta = g.theta(phi);
            let a2_def = theta.cos() * g.gamma_F.cos() - g.gamma.cos() * (phi + g.gamma_F).cos();
            close("a2", a2(&g, phi), a2_def, 1e-14);
            // Allocation (docs/model.md (17) "actual inputs"), then F_X of (1).
            let m = p.m;
            let r1 = m * g.l * theta.cos() * f1 + m * f2;
            let r2 = c.inertia_about_contact() * f1 + m * g.l * theta.cos() * f2;
            let (a, b) = (phi.cos(), -phi.sin());
            let (cc, d) = (g.l * g.gamma.cos(), g.d_l * g.gamma_F.sin());
            let det = a * d - b * cc;
            let u_m = (d * r1 - b * r2) / det;
            let f = (a * r2 - cc * r1) / det;
            let f_x = u_m * phi.sin() + f * phi.cos();
            close("(16)", wall_force_from_virtual(&c, phi, f1, f2), f_x, 1e-10);
        }
    }
}

#[test]
fn wall_reaction_agrees_with_newton_euler_about_com() {
    // J_c φ̈ = −d F + l sinθ N + l cosθ λ_V β̇ (C variant: J_c = J).
    let p = Params::default();
    let c = ContactModel::bumper(&p, Variant::C);
    let w = WallCoords {
        beta: 1.0,
        theta: 0.25,
        betad: 0.05,
        thetad: 0.3,
    };
    let (u_m, u_f) = (7.9, 0.1);
    let (_, tdd) = c.wall_accel(&w, u_m, u_f);
    let n = c.wall_reaction(&w, u_m, u_f);
    let (s, co) = w.theta.sin_cos();
    let rhs = -p.d * p.k_F * u_m * u_f + c.geom.l * s * n + c.geom.l * co * p.lambda_V * w.betad;
    close("Newton-Euler wall", p.J * tdd, rhs, 1e-13);
}

#[test]
fn ground_reactions_agree_with_newton_euler_about_com() {
    // J φ̈ = −d F − l cosθ N_g + l sinθ λ_H α̇ for the sliding model (4), C variant.
    let p = Params::default();
    let c = ContactModel::foot(&p, Variant::C);
    let g = GroundCoords {
        alpha: 0.0,
        theta: 1.1,
        alphad: 0.07,
        thetad: 0.8,
    };
    let (u_m, u_f) = (6.0, -0.2);
    let (_, tdd) = c.ground_accel(&g, u_m, u_f);
    let ng = c.ground_reaction(g.theta, g.thetad, tdd, u_m, u_f);
    let (s, co) = g.theta.sin_cos();
    let rhs = -p.d * p.k_F * u_m * u_f - c.geom.l * co * ng + c.geom.l * s * p.lambda_H * g.alphad;
    close("Newton-Euler ground", p.J * tdd, rhs, 1e-13);
    // Pinned (8): J φ̈ = −d F − l cosθ N_g − l sinθ H.
    let tdd = c.pinned_phi_dd(c.geom.phi(g.theta), u_m, u_f);
    let ng = c.ground_reaction(g.theta, g.thetad, tdd, u_m, u_f);
    let h = c.ground_friction_pinned(g.theta, g.thetad, tdd, u_m, u_f);
    let rhs = -p.d * p.k_F * u_m * u_f - c.geom.l * co * ng - c.geom.l * s * h;
    close("Newton-Euler pinned", p.J * tdd, rhs, 1e-13);
}

#[test]
fn p_and_c_agree_when_j_goes_to_zero() {
    let p = Params {
        J: 1e-13,
        ..Params::default()
    };
    let w = WallCoords {
        beta: 1.0,
        theta: 0.25,
        betad: 0.05,
        thetad: 0.3,
    };
    let g = GroundCoords {
        alpha: 0.0,
        theta: 1.0,
        alphad: 0.1,
        thetad: 0.5,
    };
    let pose = Pose {
        x: -0.1,
        z: 1.0,
        phi: 0.04,
        xd: 0.08,
        zd: -0.01,
        phid: 0.2,
    };
    let (wp, wc) = (
        ContactModel::bumper(&p, Variant::P),
        ContactModel::bumper(&p, Variant::C),
    );
    let (fp, fc) = (
        ContactModel::foot(&p, Variant::P),
        ContactModel::foot(&p, Variant::C),
    );
    let (a, b) = (wp.wall_accel(&w, 8.0, 0.1), wc.wall_accel(&w, 8.0, 0.1));
    close("wall bdd", a.0, b.0, 1e-8);
    close("wall tdd", a.1, b.1, 1e-8);
    let (a, b) = (fp.ground_accel(&g, 6.0, 0.1), fc.ground_accel(&g, 6.0, 0.1));
    close("ground add", a.0, b.0, 1e-8);
    close("ground tdd", a.1, b.1, 1e-8);
    close(
        "pinned",
        fp.pinned_phi_dd(0.3, 6.0, 0.1),
        fc.pinned_phi_dd(0.3, 6.0, 0.1),
        1e-8,
    );
    close(
        "LAV",
        limit_angular_velocity(&fp, 0.2),
        limit_angular_velocity(&fc, 0.2),
        1e-8,
    );
    let (a, b) = (ff_to_wall(&wp, &pose), ff_to_wall(&wc, &pose));
    close("impact thetad", a.thetad, b.thetad, 1e-8);
    close("impact betad", a.betad, b.betad, 1e-8);
}

#[test]
fn ff_to_wall_conserves_p_beta_and_h_and_tends_to_21() {
    let p = Params::default();
    let pose = Pose {
        x: -0.15,
        z: 1.0,
        phi: 0.0437669,
        xd: 0.0843934,
        zd: 0.003,
        phid: -0.02,
    };
    for variant in [Variant::P, Variant::C] {
        let c = ContactModel::bumper(&p, variant);
        let w = ff_to_wall(&c, &pose);
        let post = c.wall_pose(&w, c.contact_point(&pose).0);
        close("x continuous", post.x, pose.x, 1e-15);
        close("z continuous", post.z, pose.z, 1e-15);
        close("p_beta", p.m * post.zd, p.m * pose.zd, 1e-15);
        close(
            "H_P1",
            momentum_about_contact(&c, &post),
            momentum_about_contact(&c, &pose),
            1e-15,
        );
        close("contact xd", c.contact_velocity(&post).0, 0.0, 1e-15);
    }
    let cp = ContactModel::bumper(&p, Variant::P);
    let (a, b) = (ff_to_wall(&cp, &pose), ff_to_wall_paper(&cp, &pose));
    close("(21) thetad", a.thetad, b.thetad, 1e-12);
    close("(21) betad", a.betad, b.betad, 1e-12);
    close("(21) ~2.3 rad/s", a.thetad, 2.296, 2e-3);
    // The general map tends to (21) as J_c -> 0.
    let tiny = ContactModel::new(&p, p.bumper_geom(), 1e-12);
    let c = ff_to_wall(&tiny, &pose);
    close("J_c->0 thetad", c.thetad, b.thetad, 1e-8);
    close("J_c->0 betad", c.betad, b.betad, 1e-8);
    // (21) conserves ẋ and kinetic energy (J = 0).
    let post = cp.wall_pose(&a, 0.0);
    close("(21) xd", post.xd, pose.xd, 1e-15);
}

#[test]
fn w3_c_impact_golden_consistency() {
    // From the golden post-impact state (θ̇⁺, β̇⁺) and the pre-impact φ⁻, ẋ⁻ recover φ̇⁻, ż⁻ by
    // inverting the map, then check the golden kinetic-energy loss 2.4647e-3 J.
    let p = Params::default();
    let c = ContactModel::bumper(&p, Variant::C);
    let (phi, xd, thetad_p, betad_p) = (0.0437669, 0.0843934, 0.330154, -0.0513896);
    let theta = c.geom.theta(phi);
    let (s, co) = theta.sin_cos();
    let l = c.geom.l;
    let phid = (thetad_p * (p.J + p.m * l * l * s * s) - p.m * l * s * xd) / p.J;
    let zd = betad_p + l * co * thetad_p;
    let pre = Pose {
        x: -l * theta.cos(),
        z: 1.0,
        phi,
        xd,
        zd,
        phid,
    };
    let w = ff_to_wall(&c, &pre);
    close("thetad+", w.thetad, thetad_p, 1e-12);
    close("betad+", w.betad, betad_p, 1e-12);
    let post = c.wall_pose(&w, 0.0);
    let lost = kinetic_energy(&c, &pre) - kinetic_energy(&c, &post);
    close("KE lost", lost, 2.4647e-3, 1e-6);
}

#[test]
fn ff_to_ground_maps_conserve_what_they_should() {
    let p = Params::default();
    let pose = Pose {
        x: 0.0,
        z: 0.2,
        phi: 0.15,
        xd: 0.2,
        zd: -0.99,
        phid: 0.1,
    };
    for variant in [Variant::P, Variant::C] {
        let c = ContactModel::foot(&p, variant);
        let g = ff_to_pinned(&c, &pose);
        let height = c.contact_point(&pose).1;
        let post = c.ground_pose(&g, height);
        close("x", post.x, pose.x, 1e-15);
        close("z", post.z, pose.z, 1e-15);
        close(
            "H pinned",
            momentum_about_contact(&c, &post),
            momentum_about_contact(&c, &pose),
            1e-15,
        );
        let (vx, vz) = c.contact_velocity(&post);
        close("foot vx", vx, 0.0, 1e-15);
        close("foot vz", vz, 0.0, 1e-15);
        let g = ff_to_sliding(&c, &pose);
        let post = c.ground_pose(&g, height);
        close("m xd", post.xd, pose.xd, 1e-15);
        close(
            "H sliding",
            momentum_about_contact(&c, &post),
            momentum_about_contact(&c, &pose),
            1e-15,
        );
        close("foot vz sliding", c.contact_velocity(&post).1, 0.0, 1e-15);
    }
}

#[test]
fn ff_accel_matches_1() {
    let p = Params::default();
    let a = ff_accel(&p, 0.1, 8.0, 0.2);
    let (fx, fz) = resultant_forces(&p, 0.1, 8.0, 0.2);
    close("xdd", a[0] * p.m, fx, 1e-14);
    close("zdd", a[1] * p.m, fz, 1e-14);
    close("phidd", a[2] * p.J, -p.d * p.k_F * 8.0 * 0.2, 1e-14);
}

#[test]
fn validate_defaults_and_errors() {
    let p = Params::default();
    let w = p.validate().expect("defaults are valid");
    assert!(w.is_empty(), "unexpected warnings: {w:?}");
    close(
        "prop1 margin",
        crate::params::prop1_margin(&p, &p.foot_geom()),
        0.1327,
        5e-5,
    );
    let bad = Params { m: -1.0, ..p };
    let e = bad.validate().unwrap_err();
    assert_eq!(e.field, "vehicle.m");
    assert!(e.to_string().starts_with("vehicle.m: "));
    let bad = Params { J: f64::NAN, ..p };
    assert_eq!(bad.validate().unwrap_err().field, "vehicle.J");
    let bad = Params { k_F: 3.0, ..p };
    assert_eq!(bad.validate().unwrap_err().field, "vehicle.k_F");
    let bad = Params { u_M_max: 7.0, ..p };
    assert_eq!(bad.validate().unwrap_err().field, "vehicle.u_M_max");
    let mut bad = p;
    bad.bumper.below = 0.12;
    assert_eq!(bad.validate().unwrap_err().field, "vehicle.bumper");
    let warn = Params { k_F: 0.7, ..p };
    let w = warn.validate().expect("valid with warning");
    assert!(w.iter().any(|w| w.field == "vehicle.k_F"));
    let mut warn = p;
    warn.foot.below = 0.05; // γ_F < 0 for the foot
    let w = warn.validate().expect("valid with warning");
    assert!(w.iter().any(|w| w.field == "vehicle.foot"), "{w:?}");
}
