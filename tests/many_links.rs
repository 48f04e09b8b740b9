//! Nothing hard-codes three links: a 5-link limb from a scenario file runs on
//! every backend, and the backends agree.

mod common;

use trilimb_backends::scenario::Scenario;

const FIVE_LINKS: &str = r#"
name = "five"
[model]
links = 5
mass = [1.0, 0.8, 0.6, 0.4, 0.2]
length = [1.0, 0.9, 0.8, 0.7, 0.6]
[muscles]
pair = "identical"
Fmax = [4000, 3000, 2000, 1000, 500]
theta0 = "0.95*pi"
theta_min = "0.3*pi"
theta_max = "1.6*pi"
[initial]
theta = ["pi", "0.9*pi", "1.1*pi", "pi", "0.8*pi"]
[simulation]
duration = 5.0
[[conditions]]
name = "cocontract"
aA = [0.3, 0.1, 0.3, 0.1, 0.3]
aB = [0.1, 0.3, 0.1, 0.3, 0.1]
[[conditions]]
name = "passive"
aA = 0.0
aB = 0.0
"#;

#[test]
fn a_five_link_limb_runs_and_the_backends_agree() {
    let sc = Scenario::from_toml(FIVE_LINKS, "five.toml").unwrap();
    assert_eq!(sc.model().n(), 5);
    for c in ["cocontract", "passive"] {
        let run = sc.run(c).unwrap();
        let ts: Vec<_> = common::backends()
            .iter()
            .map(|b| b.simulate(sc.model(), &run).unwrap())
            .collect();
        for t in &ts {
            assert!(t.status.is_finished(), "{c}: {}", t.status);
            assert_eq!(t.final_state.theta.len(), 5);
        }
        let d = common::max_angle_difference(&ts[0], &ts[1]);
        assert!(d < 1e-4, "{c}: max |Δθ| = {d:e} rad");
    }
}
