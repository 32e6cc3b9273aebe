//! The paper's parameter sets as presets (Table 1 parts 1–3, Table 2) next to the default;
//! `decks/params/*.json` are these, checked by a test so the files cannot drift.

use crate::params::*;

/// The paper's literal loop: every n-th node in list order, class (a) held at zero.
fn paper_stage(search: f64, rows: usize, angle: f64, na: usize, nb: usize, nc: usize) -> StageValues {
    StageValues {
        search_distance: search,
        normal_angle: angle,
        remove_rows: rows,
        outline_rows: rows,
        class_a: ClassParams { upper: Some(0.05), n: na },
        class_b: ClassParams { upper: Some(1.0), n: nb },
        class_c: ClassParams { upper: None, n: nc },
        hold_class_a: true,
        coarsening: Coarsening::Literal,
        weight: WeightFunction::Paper { scale: None, min_scale: None },
        two_sided: false,
        fitted_fill: false,
    }
}

/// Table 1, part 1..=3 (verification with FE-generated targets).
pub fn table1(part: usize) -> MorphParams {
    let (rows, angle, relax_below, relax_angle) = match part {
        1 => (2, 10.0, 0.5, 30.0),
        3 => (1, 30.0, 2.0, 40.0),
        _ => (2, 30.0, 2.0, 40.0),
    };
    let mut relax = Stage::empty(Condition::MaxDistanceBelow(relax_below));
    relax.remove_rows = Some(0);
    relax.outline_rows = Some(0);
    relax.normal_angle = Some(relax_angle);
    MorphParams {
        epsilon: 0.0,
        max_iterations: 9,
        initial: paper_stage(10.0, rows, angle, 3, 2, 2),
        relax: vec![relax],
        ..MorphParams::default()
    }
}

/// Table 2 (real scan data): stages by iteration number 1–3, 4–6, 7, 8–9.
pub fn table2() -> MorphParams {
    let mut s4 = Stage::empty(Condition::IterationAtLeast(4));
    s4.class_a = Some(ClassParams { upper: Some(0.05), n: 3 });
    s4.remove_rows = Some(1);
    s4.outline_rows = Some(1);
    s4.normal_angle = Some(30.0);
    let mut s7 = Stage::empty(Condition::IterationAtLeast(7));
    s7.normal_angle = Some(50.0);
    let mut s8 = Stage::empty(Condition::IterationAtLeast(8));
    s8.class_a = Some(ClassParams { upper: Some(0.05), n: 1 });
    s8.normal_angle = Some(60.0);
    MorphParams {
        epsilon: 0.0,
        max_iterations: 9,
        initial: paper_stage(5.0, 3, 15.0, 5, 3, 3),
        relax: vec![s4, s7, s8],
        ..MorphParams::default()
    }
}

/// (file name, parameters) of every shipped preset.
pub fn all() -> Vec<(&'static str, MorphParams)> {
    vec![
        ("default.json", MorphParams::default()),
        ("paper-table1-part1.json", table1(1)),
        ("paper-table1-part2.json", table1(2)),
        ("paper-table1-part3.json", table1(3)),
        ("paper-table2-scan.json", table2()),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The files in decks/params are exactly these presets (regenerate with
    /// `TWINMORPH_WRITE_PRESETS=1 cargo test presets`).
    #[test]
    fn shipped_presets_match_the_code() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../decks/params");
        for (name, p) in all() {
            p.validate().unwrap();
            let text = serde_json::to_string_pretty(&p).unwrap() + "\n";
            let path = dir.join(name);
            if std::env::var_os("TWINMORPH_WRITE_PRESETS").is_some() {
                std::fs::create_dir_all(&dir).unwrap();
                std::fs::write(&path, &text).unwrap();
            }
            let on_disk = std::fs::read_to_string(&path).unwrap_or_default();
            assert_eq!(MorphParams::from_json(&on_disk).as_ref().ok(), Some(&p), "{name} differs from the code");
        }
    }
}
