//! Rigid modes that normal BCs hold only through normals tilted a little off a free direction
//! (an extrusion along its axis) get one scalar support each; well-held ones get none.

use twinmorph_fe::restraint::{check_restrained, held_rotations, rigid_mode_gram};
use twinmorph_fe::{Element, ElementFamily, FeModel, LoadCase, Prescribed};
use twinmorph_morph::restraint::hold_weak_modes;

/// An S4 grid of `nx` × `ns` nodes placed by `at(i, j)`.
fn grid(nx: u32, ns: u32, at: impl Fn(u32, u32) -> [f64; 3]) -> FeModel {
    let mut m = FeModel::default();
    for j in 0..ns {
        for i in 0..nx {
            m.node_ids.push(m.coords.len() as i64 + 1);
            m.coords.push(at(i, j));
        }
    }
    for j in 0..ns - 1 {
        for i in 0..nx - 1 {
            let a = nx * j + i;
            m.elements.push(Element {
                id: m.elements.len() as i64 + 1,
                type_name: "S4".into(),
                family: ElementFamily::Shell4,
                nodes: vec![a, a + 1, a + 1 + nx, a + nx],
                property: None,
            });
        }
    }
    m
}

/// An L profile extruded 40 mm along x: flange z = 0 (y 0..30), flange y = 30 (z 0..30).
fn l_profile() -> FeModel {
    grid(9, 13, |i, j| {
        let s = 5.0 * j as f64;
        let x = 5.0 * i as f64;
        if s <= 30.0 {
            [x, s, 0.0]
        } else {
            [x, 30.0, s - 30.0]
        }
    })
}

/// The weakest rigid mode's eigenvalue over the strongest.
fn weakest(m: &FeModel, load: &LoadCase) -> f64 {
    let mut p: Vec<Option<Prescribed>> = vec![None; m.coords.len()];
    for (i, q) in &load.prescribed {
        p[*i as usize] = Some(*q);
    }
    let comp: Vec<u32> = (0..m.coords.len() as u32).collect();
    rigid_mode_gram(&m.coords, &comp, &p, &held_rotations(m, &p)).weakest().0
}

/// Normal BCs on the middle of the profile (the ends unmeasured, as after a crop), with the
/// normals tilted by `tilt` rad toward ±x as a bent scan tilts them.
fn middle_normals(m: &FeModel, tilt: f64) -> LoadCase {
    let prescribed = m
        .coords
        .iter()
        .enumerate()
        .filter(|(_, p)| (10.0..=30.0).contains(&p[0]))
        .map(|(k, p)| {
            let n = if p[2] == 0.0 { [0.0, 0.0, 1.0] } else { [0.0, -1.0, 0.0] };
            let t = tilt * (p[0] - 20.0) / 10.0;
            let l = (1.0 + t * t).sqrt();
            (k as u32, Prescribed::Normal { normal: [t / l, n[1] / l, n[2] / l], value: 0.1 })
        })
        .collect();
    LoadCase { prescribed }
}

#[test]
fn an_extrusion_measured_with_tilted_normals_gets_a_support_along_its_axis() {
    let m = l_profile();
    let mut load = middle_normals(&m, 0.01);
    check_restrained(&m, &m.coords, &load).expect("held in theory by the tilt");
    let before = load.prescribed.len();
    let added = hold_weak_modes(&m, &m.coords, &mut load);
    assert!(added >= 1, "no support added");
    let supports = &load.prescribed[before..];
    let along_x = supports.iter().any(|(_, p)| matches!(p, Prescribed::Normal { normal, value } if normal[0].abs() > 0.9 && *value == 0.0));
    assert!(along_x, "no support along the extrusion: {supports:?}");
    for (k, _) in supports {
        let x = m.coords[*k as usize][0];
        assert!(!(10.0..=30.0).contains(&x), "support on a node that had a BC (x = {x})");
    }
    assert!(weakest(&m, &load) >= 1e-3, "still weak after the supports: {}", weakest(&m, &load));
}

#[test]
fn a_doubly_curved_cap_gets_no_support() {
    // an elliptic dome (a sphere would leave its rotations about the centre free)
    let (a, b) = (0.03, 0.06);
    let m = grid(9, 9, |i, j| {
        let (x, y) = (5.0 * i as f64 - 20.0, 5.0 * j as f64 - 20.0);
        [x, y, -a * x * x - b * y * y]
    });
    let prescribed = m
        .coords
        .iter()
        .enumerate()
        .filter(|(_, p)| p[0].abs() <= 15.0 && p[1].abs() <= 15.0)
        .map(|(k, p)| {
            let n = [2.0 * a * p[0], 2.0 * b * p[1], 1.0];
            let l = (n[0] * n[0] + n[1] * n[1] + 1.0).sqrt();
            (k as u32, Prescribed::Normal { normal: [n[0] / l, n[1] / l, n[2] / l], value: 0.1 })
        })
        .collect();
    let mut load = LoadCase { prescribed };
    assert_eq!(hold_weak_modes(&m, &m.coords, &mut load), 0);
}

#[test]
fn a_support_never_goes_on_a_node_that_a_constraint_moves() {
    // the far end (x ≥ 35) hangs on rigid links from the last measured column (x = 30), as a
    // rigid body's members do: those nodes follow, and a BC of their own would clash
    let mut m = l_profile();
    let nx = 9;
    for j in 0..13u32 {
        for i in 7..9u32 {
            m.mpcs.push(twinmorph_fe::Mpc::Beam { nodes: [nx * j + 6, nx * j + i] });
        }
    }
    let followers = m.follower_nodes();
    assert_eq!(followers.iter().filter(|f| **f).count(), 26);
    let mut load = middle_normals(&m, 0.01);
    let before = load.prescribed.len();
    assert!(hold_weak_modes(&m, &m.coords, &mut load) >= 1, "no support added");
    for (k, _) in &load.prescribed[before..] {
        assert!(!followers[*k as usize], "a support on follower node {k} (x = {})", m.coords[*k as usize][0]);
    }
}

#[test]
fn a_tube_held_by_its_end_rings_gets_no_support() {
    // a slender slit tube (radius 25, 500 long): its spin is a tiny share of the Gram matrix,
    // but the vector BCs of the matched end rings place it
    let m = grid(36, 101, |i, j| {
        let t = (10.0 * i as f64).to_radians();
        [25.0 * t.cos(), 25.0 * t.sin(), 5.0 * j as f64]
    });
    let mut load = LoadCase::default();
    for (k, p) in m.coords.iter().enumerate() {
        let l = (p[0] * p[0] + p[1] * p[1]).sqrt();
        let bc = if p[2] == 0.0 || p[2] == 500.0 {
            Prescribed::Vector([0.1 * p[0] / l, 0.1 * p[1] / l, 0.0])
        } else if (20.0..=480.0).contains(&p[2]) {
            Prescribed::Normal { normal: [p[0] / l, p[1] / l, 0.0], value: 0.1 }
        } else {
            continue;
        };
        load.prescribed.push((k as u32, bc));
    }
    assert!(weakest(&m, &load) < 1e-3, "the spin should be a small share: {}", weakest(&m, &load));
    assert_eq!(hold_weak_modes(&m, &m.coords, &mut load), 0);
    // without the rings nothing holds the spin but a support
    load.prescribed.retain(|(_, p)| matches!(p, Prescribed::Normal { .. }));
    assert!(hold_weak_modes(&m, &m.coords, &mut load) >= 1);
}
