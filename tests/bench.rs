//! `trilimb bench --quick --json`: every budgeted measurement is there with
//! its budget and verdict, and the scaling table covers every size. (No
//! timing is asserted: speed goals live in the benchmark, not in tests.)

use std::process::Command;

#[test]
fn bench_reports_every_budget_and_the_scaling_table() {
    let o = Command::new(env!("CARGO_BIN_EXE_trilimb"))
        .args(["bench", "--quick", "--json"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let m = v["measurements"].as_array().unwrap();
    assert!(m.len() > 20, "{} measurements", m.len());
    for x in m {
        let value = x["value"].as_f64().unwrap();
        assert!(value.is_finite() && value > 0.0, "{x}");
        assert_eq!(x["budget"].is_null(), x["pass"].is_null(), "{x}");
    }
    let budgeted: Vec<&str> = m
        .iter()
        .filter(|x| !x["budget"].is_null())
        .map(|x| x["name"].as_str().unwrap())
        .collect();
    for name in [
        "exp2 in full (600 runs): reduced",
        "exp2 in full (600 runs): newton-euler",
        "joint equilibria (fig4 balanced)",
        "fig 5A map (branches, folds, cusp)",
        "statics: one solve (exp1)",
        "explorer: one-joint slider move (fig4)",
        "explorer: limb equilibria (exp2 extreme)",
        "explorer: 10-s release (exp2 extreme, reduced)",
    ] {
        assert!(
            budgeted.contains(&name),
            "no budget for {name}: {budgeted:?}"
        );
    }
    for b in [
        "rhs: reduced",
        "rhs: newton-euler (block Schur)",
        "step: rapier-impulse",
    ] {
        assert!(m.iter().any(|x| x["name"] == b), "{b} missing");
    }
    assert_eq!(v["scaling"]["links"], serde_json::json!([3, 5, 10, 20, 50]));
    let scaled = v["scaling"]["backends"].as_array().unwrap();
    assert_eq!(scaled.len(), 2, "reduced and newton-euler");
    for b in scaled {
        assert_eq!(b["rhs_ns"].as_array().unwrap().len(), 5);
        assert!(b["wall_growth"].as_f64().unwrap().is_finite());
    }
}
