//! Editing node coordinates in place: only the coordinate fields of the edited node lines
//! change, in the style they were written (`40.` stays `41.`-like, column widths kept when
//! the new number fits), with the shortest text that reads back as exactly the new f64.

use crate::error::{DeckError, ErrorKind};
use crate::flat::FlatModel;
use crate::lex;
use crate::model::Model;
use crate::Deck;
use std::collections::HashMap;

/// Format `v` in the style of the original field text `orig`.
pub fn format_like(orig: &str, v: f64) -> String {
    let upper_e = orig.contains('E') || orig.contains('D');
    if v == v.trunc() && v.abs() < 1e15 {
        let i = v as i64;
        let sign = if v == 0.0 && v.is_sign_negative() { "-" } else { "" };
        let has_exp = orig.contains(['e', 'E', 'd', 'D']);
        if !has_exp && orig.ends_with('.') {
            return format!("{sign}{i}.");
        }
        if !has_exp && !orig.contains('.') && !orig.is_empty() {
            return format!("{sign}{i}");
        }
    }
    let s = format!("{v:?}");
    if upper_e {
        s.replace('e', "E")
    } else {
        s
    }
}

/// Replace field `k` (0-based, counted over all fields incl. the id) of a data line by
/// `new_text`, keeping its right-aligned width when possible; fields missing at the end
/// are appended as `, text`.
pub fn replace_field(line: &[u8], k: usize, new_text: &str) -> Vec<u8> {
    let spans = lex::field_spans(line);
    let present = spans.iter().rposition(|s| s.0 != s.1).map_or(0, |p| p + 1);
    if k >= present {
        let end = if present == 0 { 0 } else { spans[present - 1].1 };
        let mut out = line[..end].to_vec();
        for _ in present..k {
            out.extend_from_slice(b", 0.");
        }
        out.extend_from_slice(b", ");
        out.extend_from_slice(new_text.as_bytes());
        return out;
    }
    let (a, b) = spans[k];
    let field_start = if k == 0 { 0 } else { line[..a].iter().rposition(|&c| c == b',').map_or(0, |p| p + 1) };
    let width = b - field_start;
    let lead = a - field_start;
    let t = new_text.as_bytes();
    let mut out = Vec::with_capacity(line.len() + t.len());
    out.extend_from_slice(&line[..field_start]);
    let min_lead = usize::from(lead > 0);
    if t.len() + min_lead <= width {
        out.extend(std::iter::repeat_n(b' ', width - t.len()));
    } else {
        out.extend(std::iter::repeat_n(b' ', min_lead));
    }
    out.extend_from_slice(t);
    out.extend_from_slice(&line[b..]);
    out
}

/// Set global coordinates of nodes: edits the deck lines (through the inverse instance
/// transform for nodes written in a part or instance) and updates `flat`. Validates
/// everything before changing anything. Returns the number of lines changed.
pub fn set_coordinates(deck: &mut Deck, model: &Model, flat: &mut FlatModel, coords: &[(i64, [f64; 3])]) -> Result<usize, DeckError> {
    set_coordinates_rounded(deck, model, flat, coords, None)
}

/// Round to `digits` significant digits (the shortest text of the result then has at most
/// that many digits).
pub fn round_significant(v: f64, digits: usize) -> f64 {
    if v == 0.0 || !v.is_finite() {
        return v;
    }
    format!("{v:.*e}", digits.saturating_sub(1)).parse().unwrap_or(v)
}

/// [`set_coordinates`], writing each value as written in its own frame (part-local for
/// instance nodes) rounded to `digits` significant digits when given. CalculiX reads at most
/// 20 characters per field and silently truncates longer ones; the inverse instance
/// transform turns a short global value into a 17-digit local one, so writers for solvers
/// round here, in the frame that is written. `flat` then holds what the deck reads back as.
pub fn set_coordinates_rounded(
    deck: &mut Deck,
    model: &Model,
    flat: &mut FlatModel,
    coords: &[(i64, [f64; 3])],
    digits: Option<usize>,
) -> Result<usize, DeckError> {
    let mut plan: Vec<(usize, [f64; 3])> = Vec::with_capacity(coords.len());
    for &(id, xyz) in coords {
        let Some(&ni) = flat.node_index.get(&id) else {
            return Err(DeckError::bare(ErrorKind::UnknownNode(id)));
        };
        if let Some(v) = xyz.iter().find(|v| !v.is_finite()) {
            return Err(DeckError::bare(ErrorKind::NonFinite { id, value: *v }));
        }
        let o = flat.nodes[ni].origin;
        if o.generated && flat.nodes[ni].xyz != xyz {
            let k = ErrorKind::Invalid(format!(
                "node {id} is generated (*NGEN/*NFILL) and has no line of its own to edit; write the generation out as *NODE lines"
            ));
            return Err(DeckError::at(deck.location(o.src.file, o.src.line), k));
        }
        if let Some(p) = o.part {
            let users: Vec<&str> = model.instances.iter().filter(|i| i.part == model.parts[p].name).map(|i| i.name.as_str()).collect();
            if users.len() > 1 && flat.nodes[ni].xyz != xyz {
                return Err(DeckError::at(
                    deck.location(o.src.file, o.src.line),
                    ErrorKind::SharedPart { part: model.parts[p].name.clone(), count: users.len(), instances: users.join(", ") },
                ));
            }
        }
        plan.push((ni, xyz));
    }
    let mut changed = 0;
    let mut edits: HashMap<(usize, usize), Vec<u8>> = HashMap::new();
    for (ni, xyz) in plan {
        let node = &flat.nodes[ni];
        if node.xyz == xyz {
            continue;
        }
        let o = node.origin;
        let local = match o.instance {
            Some(k) => model.instances[k].transform.inverse(xyz),
            None => xyz,
        };
        let (local, xyz) = match digits {
            None => (local, xyz),
            Some(d) => {
                let l = local.map(|v| round_significant(v, d));
                let g = match o.instance {
                    Some(k) => model.instances[k].transform.apply(l),
                    None => l,
                };
                (l, g)
            }
        };
        let key = (o.src.file, o.src.line);
        let mut text = edits.remove(&key).unwrap_or_else(|| deck.files[o.src.file].lines[o.src.line].text.clone());
        for (c, &v) in local.iter().enumerate() {
            let spans = lex::field_spans(&text);
            let field = spans.get(c + 1).map(|&(a, b)| std::str::from_utf8(&text[a..b]).unwrap_or(""));
            let same = match field {
                Some(f) => lex::parse_real(f).is_ok_and(|old| old == v && old.is_sign_negative() == v.is_sign_negative()),
                None => v == 0.0,
            };
            if !same {
                let style = field.filter(|f| !f.is_empty()).unwrap_or("0.");
                text = replace_field(&text, c + 1, &format_like(style, v));
            }
        }
        edits.insert(key, text);
        flat.nodes[ni].xyz = xyz;
    }
    for ((f, l), text) in edits {
        if deck.files[f].lines[l].text != text {
            deck.files[f].lines[l].text = text;
            changed += 1;
        }
    }
    Ok(changed)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rounding_to_significant_digits_keeps_fields_short() {
        let v = -10.012_969_635_9 + 10.0;
        let r = round_significant(v, 12);
        assert!(format!("{r:?}").len() <= 20, "{r:?}");
        assert!((r - v).abs() <= 1e-12 * v.abs());
        assert_eq!(round_significant(0.0, 12), 0.0);
        assert_eq!(round_significant(123.5, 12), 123.5);
    }

    #[test]
    fn styles() {
        assert_eq!(format_like("40.", 41.0), "41.");
        assert_eq!(format_like("40.0", 41.0), "41.0");
        assert_eq!(format_like("40", 41.0), "41");
        assert_eq!(format_like("42.1213188", 0.1), "0.1");
        assert_eq!(format_like("1.0E+01", 1e-7), "1E-7");
        assert_eq!(format_like("1.", 1.0 / 3.0), "0.3333333333333333");
        assert_eq!(lex::parse_real(&format_like("1.", 1.0 / 3.0)).unwrap(), 1.0 / 3.0);
    }

    #[test]
    fn replace_keeps_columns() {
        let l = b"      2,          40.,          43.,           0.";
        let r = replace_field(l, 1, "41.5");
        assert_eq!(std::str::from_utf8(&r).unwrap(), "      2,         41.5,          43.,           0.");
        let r = replace_field(b"3,1.0,2.0", 2, "2.123456789012345");
        assert_eq!(std::str::from_utf8(&r).unwrap(), "3,1.0,2.123456789012345");
        let r = replace_field(b"3, 1.0, 2.0", 3, "7.5");
        assert_eq!(std::str::from_utf8(&r).unwrap(), "3, 1.0, 2.0, 7.5");
        let r = replace_field(b"3, 1.0, 2.0,", 3, "7.5");
        assert_eq!(std::str::from_utf8(&r).unwrap(), "3, 1.0, 2.0, 7.5");
    }
}
