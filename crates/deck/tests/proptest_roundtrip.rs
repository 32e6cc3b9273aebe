//! Property tests on generated decks (random case, blanks, TABs, comments, CRLF, Fortran
//! number forms, continued element records, missing final newline): parse→write is the
//! identity, and editing coordinates then parsing gives exactly the new coordinates.

use proptest::prelude::*;
use std::path::Path;
use twinmorph_deck::{LoadedDeck, ParseOptions};

#[derive(Debug, Clone)]
struct Gen {
    text: String,
    coords: Vec<(i64, [f64; 3])>,
}

fn number_text(v: f64, style: u8) -> String {
    match style % 5 {
        0 => format!("{v:?}"),
        1 => format!("{v:e}"),
        2 => format!("{v:E}").replace('E', "d"),
        3 if v == v.trunc() && v.abs() < 1e9 => format!("{}.", v as i64),
        3 => format!("{v:?}"),
        _ => {
            let s = format!("{v:?}");
            if let Some(rest) = s.strip_prefix("0.") {
                format!(".{rest}")
            } else {
                s
            }
        }
    }
}

fn coordinate() -> impl Strategy<Value = f64> {
    prop_oneof![
        (-1000i32..1000).prop_map(f64::from),
        -1.0e3f64..1.0e3,
        -1.0e-3f64..1.0e-3,
        (-1.0e6f64..1.0e6).prop_map(|v| (v * 8.0).round() / 8.0),
    ]
}

fn keyword(name: &'static str, case: u8, blanks: bool) -> String {
    let n = match case % 3 {
        0 => name.to_string(),
        1 => name.to_ascii_lowercase(),
        _ => name.chars().enumerate().map(|(i, c)| if i % 2 == 0 { c.to_ascii_lowercase() } else { c }).collect(),
    };
    // ccx and Abaqus ignore blanks in keywords: `*ENDSTEP` = `*END  STEP`.
    match (blanks, case % 2) {
        (false, _) => n,
        (true, 0) => n.replace(' ', ""),
        (true, _) => n.replace(' ', "  "),
    }
}

prop_compose! {
    fn deck()(
        n in 4usize..24,
        xyz in prop::collection::vec((coordinate(), coordinate(), coordinate(), any::<u8>(), any::<bool>()), 24),
        pad in prop::collection::vec(0usize..6, 24),
        crlf in any::<bool>(),
        final_nl in any::<bool>(),
        case in any::<u8>(),
        tabs in any::<bool>(),
        comments in prop::collection::vec(any::<bool>(), 24),
        split in any::<bool>(),
    ) -> Gen {
        let nl = if crlf { "\r\n" } else { "\n" };
        let sep = if tabs { ",\t" } else { ", " };
        let mut lines: Vec<String> = vec!["** generated deck".into(), format!("*{}", keyword("HEADING", case, false)), "free text, with commas".into()];
        lines.push(format!("*{} , NSET = N ALL", keyword("NODE", case, false)));
        let mut coords = Vec::new();
        for i in 0..n {
            let (x, y, z, style, two_d) = xyz[i];
            let id = (i + 1) as i64;
            let z = if two_d { 0.0 } else { z };
            let mut l = format!("{}{id}", " ".repeat(pad[i]));
            l.push_str(&format!("{sep}{}{sep}{}", number_text(x, style), number_text(y, style / 5)));
            if !two_d { l.push_str(&format!("{sep}{}", number_text(z, style / 25))); }
            lines.push(l);
            if comments[i] { lines.push(if i % 2 == 0 { "**".into() } else { "   ".into() }); }
            coords.push((id, [x, y, z]));
        }
        lines.push(format!("*{}, TYPE=S4R, ELSET=PLATE", keyword("ELEMENT", case, false)));
        for e in 0..(n / 4) {
            let b = (4 * e + 1) as i64;
            if split {
                lines.push(format!("{},{b}, {},", e + 1, b + 1));
                lines.push(format!("  {}, {}", b + 2, b + 3));
            } else {
                lines.push(format!("{}, {b}, {}, {}, {}", e + 1, b + 1, b + 2, b + 3));
            }
        }
        lines.push("*NSET, NSET=ALLG, GENERATE".into());
        lines.push(format!("1, {n}, 1"));
        lines.push("*NSET,NSET=BOTH".into());
        lines.push("ALLG, 1,".into());
        lines.push(format!("*{}, ELSET=PLATE, MATERIAL=STEEL", keyword("SHELL SECTION", case, true)));
        lines.push("1.5".into());
        lines.push("*MATERIAL, NAME=STEEL\n*ELASTIC\n210000., .3".replace('\n', nl));
        lines.push(format!("*STEP\n*STATIC\n*{}", keyword("END STEP", case, true)).replace('\n', nl));
        let mut text = lines.join(nl);
        if final_nl { text.push_str(nl); }
        Gen { text, coords }
    }
}

fn load(text: &str) -> LoadedDeck {
    LoadedDeck::from_bytes(Path::new("gen.inp"), text.as_bytes(), &ParseOptions::default()).unwrap()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]

    #[test]
    fn parse_write_is_identity(g in deck()) {
        let d = load(&g.text);
        prop_assert_eq!(&d.write_files()[0].1, g.text.as_bytes());
        let got: Vec<(i64, [f64; 3])> = d.flat.nodes.iter().map(|n| (n.id, n.xyz)).collect();
        prop_assert_eq!(got, g.coords.clone());
        prop_assert_eq!(d.flat.nsets["BOTH"].len(), g.coords.len() + 1);
        prop_assert_eq!(d.model.steps.len(), 1);
    }

    #[test]
    fn edited_coordinates_read_back_exactly(
        g in deck(),
        new in prop::collection::vec((any::<bool>(), coordinate(), coordinate(), coordinate()), 24),
    ) {
        let mut d = load(&g.text);
        let edits: Vec<(i64, [f64; 3])> = g.coords.iter().zip(&new)
            .filter(|(_, e)| e.0)
            .map(|((id, _), e)| (*id, [e.1, e.2, e.3]))
            .collect();
        d.set_coordinates(&edits).unwrap();
        let text = String::from_utf8(d.write_files()[0].1.clone()).unwrap();
        let again = load(&text);
        let mut expect = g.coords.clone();
        for (id, xyz) in &edits {
            expect[(*id - 1) as usize].1 = *xyz;
        }
        let got: Vec<(i64, [f64; 3])> = again.flat.nodes.iter().map(|n| (n.id, n.xyz)).collect();
        prop_assert_eq!(got, expect);
        // Only lines of edited nodes changed.
        let edited: std::collections::HashSet<i64> = edits.iter().filter(|(id, xyz)| g.coords[(*id - 1) as usize].1 != *xyz).map(|e| e.0).collect();
        let old_lines: Vec<&str> = g.text.split('\n').collect();
        let new_lines: Vec<&str> = text.split('\n').collect();
        prop_assert_eq!(old_lines.len(), new_lines.len());
        for n in &d.flat.nodes {
            let li = n.origin.src.line;
            let same = old_lines[li] == new_lines[li];
            prop_assert_eq!(same, !edited.contains(&n.id), "line {}: {} -> {}", li + 1, old_lines[li], new_lines[li]);
        }
        let changed = old_lines.iter().zip(&new_lines).filter(|(a, b)| a != b).count();
        prop_assert_eq!(changed, edited.len());
    }
}
