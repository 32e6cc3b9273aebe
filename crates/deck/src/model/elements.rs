//! Element types: how many nodes each known type has (for record joining and checks), and
//! which ones the typed view models beyond counting.

/// Node count of a known element type (upper-case name), `None` for unknown types.
pub fn expected_nodes(type_name: &str) -> Option<usize> {
    Some(match type_name {
        "R3D3" | "S3" | "S3R" | "STRI3" | "M3D3" | "CPS3" | "CPE3" | "CAX3" | "B32" | "B32R" | "T3D3" | "D" => 3,
        "R3D4" | "S4" | "S4R" | "S4R5" | "M3D4" | "M3D4R" | "CPS4" | "CPS4R" | "CPE4" | "CPE4R" | "CAX4" | "CAX4R" | "C3D4" | "F3D4" => 4,
        "RB3D2" | "B31" | "B31R" | "B21" | "T3D2" | "T2D2" | "SPRINGA" | "SPRING2" | "DASHPOTA" | "DASHPOT2" | "GAPUNI" => 2,
        "S6" | "M3D6" | "CPS6" | "CPE6" | "CAX6" | "C3D6" | "F3D6" => 6,
        "S8" | "S8R" | "S8R5" | "M3D8" | "M3D8R" | "CPS8" | "CPS8R" | "CPE8" | "CPE8R" | "CAX8" | "CAX8R" | "C3D8" | "C3D8R" | "C3D8I"
        | "F3D8" | "F3D8R" | "F3D8I" => 8,
        "C3D10" | "C3D10T" => 10,
        "C3D15" => 15,
        "C3D20" | "C3D20R" => 20,
        "DCOUP3D" | "MASS" | "SPRING1" | "DASHPOT1" => 1,
        _ => return None,
    })
}

/// Types the typed view and the solvers model (the rest is kept and counted).
pub fn is_typed(type_name: &str) -> bool {
    matches!(type_name, "S3" | "S3R" | "S4" | "S4R" | "STRI3" | "M3D3" | "M3D4" | "B31")
}

/// Whether node id 0 is a legal connectivity entry (ccx network elements: inlet/outlet).
pub fn allows_node_zero(type_name: &str) -> bool {
    type_name == "D"
}

/// Corner nodes (0-based positions in the connectivity) of face `label` of an element,
/// for `*SURFACE` → `*TIE` resolution. `None` when not known.
pub fn face(type_name: &str, label: &str) -> Option<Vec<usize>> {
    let shell = |n: usize| -> Option<Vec<usize>> {
        match label {
            "" | "SPOS" | "SNEG" | "S1" | "S2" => Some((0..n).collect()),
            "S3" | "S4" | "S5" | "S6" => {
                let k = label[1..].parse::<usize>().ok()? - 3;
                (k < n).then(|| vec![k, (k + 1) % n])
            }
            _ => None,
        }
    };
    match type_name {
        "S3" | "S3R" | "STRI3" | "M3D3" | "S6" | "M3D6" => shell(3),
        "S4" | "S4R" | "S4R5" | "M3D4" | "M3D4R" | "S8" | "S8R" | "S8R5" | "M3D8" | "M3D8R" => shell(4),
        "C3D8" | "C3D8R" | "C3D8I" | "C3D20" | "C3D20R" => {
            let f: &[usize] = match label {
                "S1" => &[0, 1, 2, 3],
                "S2" => &[4, 7, 6, 5],
                "S3" => &[0, 4, 5, 1],
                "S4" => &[1, 5, 6, 2],
                "S5" => &[2, 6, 7, 3],
                "S6" => &[3, 7, 4, 0],
                _ => return None,
            };
            Some(f.to_vec())
        }
        "C3D4" | "C3D10" => {
            let f: &[usize] = match label {
                "S1" => &[0, 1, 2],
                "S2" => &[0, 3, 1],
                "S3" => &[1, 3, 2],
                "S4" => &[2, 3, 0],
                _ => return None,
            };
            Some(f.to_vec())
        }
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_and_faces() {
        assert_eq!(expected_nodes("S4R"), Some(4));
        assert_eq!(expected_nodes("C3D20R"), Some(20));
        assert_eq!(expected_nodes("U1"), None);
        assert!(is_typed("STRI3") && !is_typed("S8R"));
        assert_eq!(face("S4R", "SPOS"), Some(vec![0, 1, 2, 3]));
        assert_eq!(face("S4R", "S6"), Some(vec![3, 0]));
        assert_eq!(face("C3D8R", "S2"), Some(vec![4, 7, 6, 5]));
        assert_eq!(face("C3D8R", "SPOS"), None);
    }
}
