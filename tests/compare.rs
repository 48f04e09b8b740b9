//! `trilimb compare`: every backend against `reduced`, with the documented
//! schema, and rapier's time-step study on Exp 1.

mod common;

use serde_json::Value;
use std::process::Command;

fn json(args: &[&str]) -> Value {
    common::trilimb_json(args)
}

#[test]
fn compare_exp1_measures_every_backend_and_the_time_step_study_converges() {
    let v = json(&["compare", "exp1", "--json"]);
    assert_eq!(v["reference"], "reduced");
    let backends = v["backends"].as_object().unwrap();
    for name in [
        "reduced",
        "newton-euler",
        "rapier-multibody",
        "rapier-impulse",
    ] {
        let b = &backends[name];
        for c in ["medium", "strong", "extreme"] {
            let r = &b[c];
            for key in [
                "final_deg",
                "max_dev_deg",
                "final_dev_deg",
                "distinct_postures",
                "decay_rate",
                "max_gap_m",
                "energy_drift",
                "wall_s",
            ] {
                assert!(r.get(key).is_some(), "{name} {c}: no {key}");
            }
            assert!(
                r["final_dev_deg"].as_f64().unwrap() < 0.5,
                "{name} {c}: {r}"
            );
            assert_eq!(r["same_as_reference"], 1.0);
        }
    }
    // Damping grows with co-contraction on every backend, and the fitted
    // decay rate is the slowest mode's at the final posture (within 10 %).
    for (name, b) in backends {
        let rate = |c: &str| b[c]["decay_rate"].as_f64().unwrap();
        assert!(
            rate("medium") < rate("strong") && rate("strong") < rate("extreme"),
            "{name}"
        );
        for c in ["medium", "strong", "extreme"] {
            let eig = v["eigen_decay_rate"][c].as_f64().unwrap();
            assert!(
                (rate(c) - eig).abs() < 0.1 * eig,
                "{name} {c}: fitted {} vs {eig}",
                rate(c)
            );
        }
    }
    // Time-step study: the deviation from reduced shrinks with the step.
    for kind in ["rapier-multibody", "rapier-impulse"] {
        let dev = |dt: &str| {
            let name = if dt.is_empty() {
                kind.to_string()
            } else {
                format!("{kind}@dt={dt}")
            };
            backends[&name]["medium"]["max_dev_deg"].as_f64().unwrap()
        };
        let series = [
            dev("0.016666666666666666"),
            dev("0.008333333333333333"),
            dev(""),
            dev("0.0020833333333333333"),
            dev("0.0010416666666666667"),
        ];
        for w in series.windows(2) {
            assert!(w[1] < w[0], "{kind}: {series:?}");
        }
    }
    // Gaps only where joints can open.
    assert!(backends["rapier-multibody"]["medium"]["max_gap_m"].is_null());
    assert!(
        backends["rapier-impulse"]["medium"]["max_gap_m"]
            .as_f64()
            .unwrap()
            < 1e-3
    );
}

#[test]
fn compare_drift_sets_joint_springs_against_the_plain_method() {
    let v = json(&["compare", "drift", "--duration", "30", "--json"]);
    let b = &v["backends"];
    let gap = |name: &str| b[name]["medium"]["max_gap_m"].as_f64().unwrap();
    // With springs the gap is held; without, it only grows (here from
    // integration error alone) — at tight tolerances both are tiny.
    assert!(gap("newton-euler") < 1e-2);
    assert!(gap("newton-euler@ks=0,kd=0,rtol=1e-6,atol=1e-9") < gap("newton-euler@ks=0,kd=0"));
    for name in ["newton-euler", "rapier-impulse"] {
        assert!(
            b[name]["medium"]["gap_fraction_below_1mm"]
                .as_f64()
                .is_some(),
            "{name}"
        );
    }
    // Every variant ran a passive run too.
    assert_eq!(
        v["passive"].as_object().unwrap().len(),
        b.as_object().unwrap().len()
    );
}

#[test]
fn bad_variants_are_input_errors() {
    for list in [
        "bullet",
        "newton-euler@rtol=abc",
        "newton-euler@frobnicate=1",
        "rapier-impulse@dt=-1",
        "rapier-impulse@dt=0",
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_trilimb"))
            .args(["compare", "exp1", "--backends", list])
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "{list}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains("--backends"), "{list}: {err}");
    }
}

/// `[compare] not_run` (docs/scenarios.md): the selen-arm names the one
/// variant the report's all-variant sections leave out, with its reason;
/// an entry without a reason, or with a field the schema does not have, is
/// refused naming the field.
#[test]
fn a_scenario_names_the_variants_not_to_run_with_their_reason() {
    let sc = trilimb_backends::scenario::Scenario::builtin("selen-arm").unwrap();
    let not_run = sc.not_run();
    assert_eq!(not_run.len(), 1);
    assert_eq!(not_run[0].backend, "opensim@integrator=verlet");
    assert!(not_run[0].why.contains("stalls"), "{}", not_run[0].why);
    let text = sc.text().to_string();
    let with = |entry: &str| {
        let t = text.replace(
            "not_run = [\n    { backend = \"opensim@integrator=verlet\", why",
            &format!("not_run = [\n    {entry}, {{ backend = \"x\", why"),
        );
        assert_ne!(t, text, "the entry was placed");
        trilimb_backends::scenario::Scenario::from_toml(&t, "selen-arm.toml")
            .map(|_| ())
            .unwrap_err()
            .to_string()
    };
    let e = with("{ backend = \"rapier-impulse\" }");
    assert!(e.contains("why"), "{e}");
    let e = with("{ backend = \"rapier-impulse\", why = \"w\", when = 1 }");
    assert!(e.contains("when"), "{e}");
}
