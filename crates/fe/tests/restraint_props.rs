//! Properties of the rigid-body restraint check: the number of free modes is a property of
//! the configuration, not of where it sits in space or of its size.

use proptest::prelude::*;
use twinmorph_fe::restraint::check_restrained;
use twinmorph_fe::{Element, ElementFamily, FeModel, LoadCase, Prescribed};

/// 4 × 4 quad grid of spacing `h`, placed by rotation (axis, angle) and translation.
fn placed_plate(axis: [f64; 3], angle: f64, t: [f64; 3], h: f64) -> (FeModel, impl Fn([f64; 3]) -> [f64; 3]) {
    let l = (axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]).sqrt();
    let k = axis.map(|c| c / l);
    let (s, c) = angle.sin_cos();
    let rot = move |x: [f64; 3]| {
        let kx = [k[1] * x[2] - k[2] * x[1], k[2] * x[0] - k[0] * x[2], k[0] * x[1] - k[1] * x[0]];
        let kd = k[0] * x[0] + k[1] * x[1] + k[2] * x[2];
        [0, 1, 2].map(|d| x[d] * c + kx[d] * s + k[d] * kd * (1.0 - c))
    };
    let mut m = FeModel::default();
    for j in 0..5 {
        for i in 0..5 {
            let x = rot([i as f64 * h, j as f64 * h, 0.0]);
            m.node_ids.push(m.coords.len() as i64 + 1);
            m.coords.push([x[0] + t[0], x[1] + t[1], x[2] + t[2]]);
        }
    }
    for j in 0..4u32 {
        for i in 0..4u32 {
            let a = j * 5 + i;
            m.elements.push(Element {
                id: m.elements.len() as i64 + 1,
                type_name: "S4".into(),
                family: ElementFamily::Shell4,
                nodes: vec![a, a + 1, a + 6, a + 5],
                property: None,
            });
        }
    }
    (m, rot)
}

fn free_modes(m: &FeModel, lc: &LoadCase) -> usize {
    match check_restrained(m, &m.coords, lc) {
        Ok(()) => 0,
        Err(e) => {
            let s = e.to_string();
            let i = s.find(" rigid-body mode(s)").expect("message names the mode count");
            s[..i].rsplit(' ').next().unwrap().parse().unwrap()
        }
    }
}

fn vectors(nodes: &[u32]) -> Vec<(u32, Prescribed)> {
    nodes.iter().map(|&k| (k, Prescribed::Vector([0.0; 3]))).collect()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn mode_count_is_invariant_under_placement(
        axis in prop::array::uniform3(-1.0f64..1.0).prop_filter("axis", |a| a.iter().map(|c| c * c).sum::<f64>() > 0.01),
        angle in -3.1f64..3.1,
        t in prop::array::uniform3(-1e4f64..1e4),
        h in 0.01f64..100.0,
    ) {
        let (m, rot) = placed_plate(axis, angle, t, h);
        let n = rot([0.0, 0.0, 1.0]);
        // Three corners: held.
        prop_assert_eq!(free_modes(&m, &LoadCase { prescribed: vectors(&[0, 4, 24]) }), 0);
        // Three collinear nodes on one edge: the rotation about that edge is free.
        prop_assert_eq!(free_modes(&m, &LoadCase { prescribed: vectors(&[0, 2, 4]) }), 1);
        // Two nodes: the rotation about their line is free as well.
        prop_assert_eq!(free_modes(&m, &LoadCase { prescribed: vectors(&[0, 24]) }), 1);
        // Normal constraints everywhere on the flat plate: 3 in-plane modes stay free.
        let normal_only = LoadCase {
            prescribed: (0..25u32).map(|k| (k, Prescribed::Normal { normal: n, value: 0.0 })).collect(),
        };
        prop_assert_eq!(free_modes(&m, &normal_only), 3);
        // One full vector node adds the two in-plane translations; the in-plane rotation about
        // it is still free.
        let mut one = normal_only.clone();
        one.prescribed[12].1 = Prescribed::Vector([0.0; 3]);
        prop_assert_eq!(free_modes(&m, &one), 1);
        // Nothing prescribed: all six.
        prop_assert_eq!(free_modes(&m, &LoadCase::default()), 6);
    }
}
