//! Spot welds against a solid reference: lap joints of two sheets, modelled as shells joined by
//! B31 welds, must be within 5 % of fine C3D20R models of the same joints (`examples/weld_reference.rs`).

mod common;

use common::lap_joint::{joints, Pull};
use common::ratio_ok;

/// Stiffness in N/mm of the solid models: ccx 2.20, C3D20R of in-plane size nugget/8 and 4
/// layers per sheet, the sheets joined only over the square nuggets. Made by
/// `scripts/bench full 7` (the example `weld_reference`, 2026-12-24, values as it printed
/// them); the solids of twice that size differ from these by at most 0.7 %.
const SOLID: [(&str, Pull, f64); 6] = [
    ("one weld", Pull::Shear, 30793.4),
    ("one weld", Pull::Peel, 19.5),
    ("unequal sheets", Pull::Shear, 29750.1),
    ("unequal sheets", Pull::Peel, 15.2),
    ("seam of three", Pull::Shear, 94509.2),
    ("seam of three", Pull::Peel, 59.8),
];

#[test]
fn spot_welds_on_meshes_finer_than_the_nugget_are_as_stiff_as_the_solid_joint() {
    for joint in joints() {
        for &(_, pull, solid) in SOLID.iter().filter(|s| s.0 == joint.name) {
            for h in [joint.nugget / 2.0, joint.nugget / 4.0] {
                let name = format!("{} in {pull:?}, shells of {h} mm", joint.name);
                ratio_ok(&name, joint.builtin_stiffness(h, pull), solid, 0.05);
            }
        }
    }
}
