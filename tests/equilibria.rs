//! Equilibria of the isolated joint and of the full limb.

use proptest::prelude::*;
use std::f64::consts::PI;
use std::sync::Arc;
use trilimb_analysis::distinct_postures;
use trilimb_analysis::equilibria::{SearchSettings, joint_equilibria, limb_equilibria};
use trilimb_backends::scenario::Scenario;
use trilimb_backends::{Backend, BaseAnchor, LimbModel, Link, Reduced};
use trilimb_muscles::{AntagonistPair, Voigt, VoigtParams};

/// A one-joint model with an identical pair built from the flexor's
/// parameters `p` (in joint angles).
fn identical_joint(p: VoigtParams) -> LimbModel {
    let pair = AntagonistPair::new(
        Arc::new(Voigt::new(p).unwrap()),
        Arc::new(Voigt::new(p.reflected()).unwrap()),
        0.5 * 0.2_f64.sin(),
    )
    .unwrap();
    LimbModel::builder()
        .link(Link::rod(5.0, 1.0), pair)
        .base(BaseAnchor::Centre)
        .gravity([0.0, 0.0])
        .build()
        .unwrap()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]
    /// The paper's theorem ("Conditions for monostability"): identical
    /// muscles give exactly one equilibrium, for any activations — under the
    /// hypothesis its proof uses without stating it, that the force-length
    /// optimum lies at the middle of the range, θ0 = (θmin + θmax)/2 (true
    /// of Fig 3 and of Exp 1).
    #[test]
    fn identical_muscles_with_a_centred_optimum_have_exactly_one_equilibrium(
        aa in 0.0f64..1.0, ab in 0.0f64..1.0,
        lo in 0.0f64..2.5, width in 0.5f64..3.7,
        kpe in 0.01f64..1.0, kl_scale in 0.05f64..3.0, fmax in 0.1f64..100.0,
    ) {
        let hi = (lo + width).min(2.0 * PI);
        let p = VoigtParams {
            fmax, x0: 0.5 * (lo + hi), xmin: lo, xmax: hi, kpe,
            kl: kl_scale * trilimb_muscles::curves::default_kl(),
            kv: 2.0,
        };
        let eq = joint_equilibria(&identical_joint(p), &[aa, ab]).unwrap();
        prop_assert_eq!(eq.len(), 1, "{:?}", eq.iter().map(|e| e.theta[0]).collect::<Vec<_>>());
        prop_assert!(eq[0].is_stable() || eq[0].stability == trilimb_analysis::stability::Stability::Centre);
    }
}

#[test]
fn identical_muscles_with_an_off_centre_optimum_can_be_bistable() {
    // Found by the property test before its hypothesis was made explicit:
    // optimum at 1 rad in a range centred near 3.4 rad, a narrow force-length
    // curve, and a strong imbalance give three equilibria (two stable).
    let p = VoigtParams {
        fmax: 1.0,
        x0: 1.0,
        xmin: 0.665,
        xmax: 6.2,
        kpe: 0.1,
        kl: 0.2 * trilimb_muscles::curves::default_kl(),
        kv: 2.0,
    };
    let eq = joint_equilibria(&identical_joint(p), &[0.96, 0.0]).unwrap();
    assert_eq!(
        eq.len(),
        3,
        "{:?}",
        eq.iter().map(|e| e.theta[0]).collect::<Vec<_>>()
    );
    assert_eq!(eq.iter().filter(|e| e.is_stable()).count(), 2);
}

#[test]
fn exp2_stable_equilibria_are_the_simulated_final_postures() {
    // Paper: 1 (medium), 2 (strong), 6 (extreme) distinct final postures.
    // The model gives 1, 1, 6 — by simulation and by the exhaustive search.
    let sc = Scenario::builtin("exp2").unwrap();
    for (c, expected) in [("medium", 1), ("strong", 1), ("extreme", 6)] {
        let act = sc.condition(c).unwrap().schedule.at(0.0);
        let set = limb_equilibria(sc.model(), &act, &SearchSettings::default()).unwrap();
        assert_eq!(set.stable.len(), expected, "{c}: stable equilibria");
        let finals: Vec<Vec<f64>> = sc
            .runs(c)
            .unwrap()
            .iter()
            .map(|r| Reduced.simulate(sc.model(), r).unwrap().final_state.theta)
            .collect();
        let groups = distinct_postures(&finals, 1f64.to_radians());
        assert_eq!(groups.len(), expected, "{c}: distinct final postures");
        for g in &groups {
            let near = set.stable.iter().any(|e| {
                e.theta
                    .iter()
                    .zip(&g.representative)
                    .all(|(a, b)| (a - b).abs() < 0.01f64.to_radians())
            });
            assert!(
                near,
                "{c}: final posture {:?} is no stable equilibrium",
                g.representative
            );
        }
    }
}

#[test]
fn deflation_finds_every_extreme_equilibrium_from_fewer_starts_than_plain_newton() {
    let sc = Scenario::builtin("exp2").unwrap();
    let act = sc.condition("extreme").unwrap().schedule.at(0.0);
    let full = limb_equilibria(sc.model(), &act, &SearchSettings::default()).unwrap();
    assert_eq!((full.stable.len(), full.unstable.len()), (6, 9));
    let count = |starts, seed, deflation| {
        let s = SearchSettings {
            starts,
            seed,
            deflation,
            ..SearchSettings::default()
        };
        let set = limb_equilibria(sc.model(), &act, &s).unwrap();
        set.stable.len() + set.unstable.len()
    };
    let (mut deflated, mut plain) = (0, 0);
    for seed in 1..=4 {
        let d = count(64, seed, true);
        let p = count(64, seed, false);
        assert_eq!(d, 15, "seed {seed}: 64 deflated starts find all 15");
        assert!(d >= p, "seed {seed}: deflation never finds fewer");
        deflated += d;
        plain += p;
    }
    assert!(
        plain < deflated,
        "plain Newton from 64 starts found {plain} of {deflated}"
    );
}
