//! Data records of a block: fields per line, element records continued over lines,
//! id lists with set names, and `GENERATE` ranges checked before anything is allocated.

use super::{SetItem, Src};
use crate::deck::DataLine;
use crate::error::{clip, DeckError, ErrorKind, QUOTE_MAX};
use crate::lex;
use crate::Deck;

/// The most members a single `GENERATE` line may produce.
pub const MAX_GENERATE: u64 = 50_000_000;
pub const MAX_ID: i64 = i32::MAX as i64;

/// One logical record: its fields (trimmed, trailing empty fields dropped) and first line.
#[derive(Debug)]
pub struct Rec<'a> {
    pub fields: Vec<&'a str>,
    pub src: Src,
}

pub fn fields_of(text: &str) -> Vec<&str> {
    let mut f: Vec<&str> = lex::field_spans(text.as_bytes()).into_iter().map(|(a, b)| &text[a..b]).collect();
    while f.last().is_some_and(|s| s.is_empty()) {
        f.pop();
    }
    f
}

fn ends_with_comma(text: &str) -> bool {
    text.trim_end_matches([' ', '\t']).ends_with(',')
}

/// One record per data line.
pub fn line_records<'a>(deck: &'a Deck, data: &[DataLine]) -> Vec<Rec<'a>> {
    data.iter().map(|d| Rec { fields: fields_of(text(deck, d)), src: Src { file: d.file, line: d.line } }).collect()
}

fn text<'a>(deck: &'a Deck, d: &DataLine) -> &'a str {
    deck.files[d.file].lines[d.line].as_str()
}

/// Element records: a record continues on the next data line while it ends in `,` and has
/// fewer than `need` fields (`need` = 1 + node count; `None` for unknown types: continue
/// while lines end in `,`). A trailing `,` before the next keyword (or the end) only ends
/// the record (ccx reads such decks) unless the record still lacks nodes: then it is an
/// error, `at_end` telling which (no keyword follows the block).
pub fn element_records<'a>(deck: &'a Deck, data: &[DataLine], need: Option<usize>, at_end: bool) -> Result<Vec<Rec<'a>>, DeckError> {
    let mut out = Vec::new();
    let mut cur: Option<Rec<'a>> = None;
    for d in data {
        let line = text(deck, d);
        let f = fields_of(line);
        let rec = match cur.take() {
            Some(mut r) => {
                r.fields.extend(f);
                r
            }
            None => Rec { fields: f, src: Src { file: d.file, line: d.line } },
        };
        let more = ends_with_comma(line) && need.is_none_or(|n| rec.fields.len() < n);
        if more {
            cur = Some(rec);
        } else {
            out.push(rec);
        }
    }
    if let Some(rec) = cur {
        if need.is_none() {
            out.push(rec);
        } else if let Some(last) = data.last() {
            let kind = if at_end { ErrorKind::EofInContinuation } else { ErrorKind::KeywordInContinuation };
            return Err(DeckError::at(deck.location(last.file, last.line), kind));
        }
    }
    Ok(out)
}

pub fn err(deck: &Deck, src: Src, kind: ErrorKind) -> DeckError {
    DeckError::at(deck.location(src.file, src.line), kind)
}

/// A real of the model view: finite (an overflowing `1e400` is refused like a non-number).
pub fn real(deck: &Deck, src: Src, field: &str, what: &str) -> Result<f64, DeckError> {
    let v = lex::parse_real(field).map_err(|k| {
        let k = match k {
            ErrorKind::BadNumber { field, .. } => ErrorKind::BadNumber { field, context: what.to_string() },
            k => k,
        };
        err(deck, src, clipped(k))
    })?;
    if !v.is_finite() {
        let k = ErrorKind::NumberNotFinite { field: clip(field, QUOTE_MAX), context: what.to_string() };
        return Err(err(deck, src, k));
    }
    Ok(v)
}

pub fn int(deck: &Deck, src: Src, field: &str, what: &str) -> Result<i64, DeckError> {
    if let Some((inst, label)) = lex::instance_label(field) {
        let msg = format!(
            "`{}` names {what} {label} of instance {inst}: instance-qualified labels are not supported",
            clip(field.trim(), QUOTE_MAX)
        );
        return Err(err(deck, src, ErrorKind::Invalid(msg)));
    }
    lex::parse_int(field).map_err(|k| {
        let k = match k {
            ErrorKind::BadInteger { field, context } if context.is_empty() => ErrorKind::BadInteger { field, context: what.to_string() },
            k => k,
        };
        err(deck, src, clipped(k))
    })
}

/// The quoted field of a number error cut to [`QUOTE_MAX`] characters: the line may come
/// from a file that is not a deck.
fn clipped(k: ErrorKind) -> ErrorKind {
    match k {
        ErrorKind::BadNumber { field, context } => ErrorKind::BadNumber { field: clip(&field, QUOTE_MAX), context },
        ErrorKind::BadInteger { field, context } => ErrorKind::BadInteger { field: clip(&field, QUOTE_MAX), context },
        ErrorKind::BlankInNumber { field } => ErrorKind::BlankInNumber { field: clip(&field, QUOTE_MAX) },
        k => k,
    }
}

/// An id that must be in 1..=i32::MAX.
pub fn id(deck: &Deck, src: Src, field: &str, what: &'static str) -> Result<i64, DeckError> {
    let v = int(deck, src, field, what)?;
    if v <= 0 || v > MAX_ID {
        return Err(err(deck, src, ErrorKind::IdOutOfRange { what, id: v }));
    }
    Ok(v)
}

/// Members of a `*NSET`/`*ELSET` block.
pub fn set_items(deck: &Deck, recs: &[Rec<'_>], generate: bool, what: &'static str) -> Result<Vec<SetItem>, DeckError> {
    let mut items = Vec::new();
    for r in recs {
        if generate {
            let start = id(deck, r.src, r.fields.first().copied().unwrap_or(""), what)?;
            let end = id(deck, r.src, r.fields.get(1).copied().unwrap_or(""), what)?;
            let step = match r.fields.get(2) {
                Some(s) if !s.is_empty() => int(deck, r.src, s, "GENERATE increment")?,
                _ => 1,
            };
            if step <= 0 {
                return Err(err(deck, r.src, ErrorKind::GenerateStep { step }));
            }
            if end < start {
                return Err(err(deck, r.src, ErrorKind::GenerateBackwards { start, end }));
            }
            let count = ((end - start) / step) as u64 + 1;
            if count > MAX_GENERATE {
                return Err(err(deck, r.src, ErrorKind::GenerateTooLarge { start, end, step, count, limit: MAX_GENERATE }));
            }
            items.reserve(count as usize);
            items.extend((0..count as i64).map(|k| SetItem::Id(start + k * step)));
        } else {
            for f in r.fields.iter().filter(|f| !f.is_empty()) {
                if lex::looks_integer(f) {
                    items.push(SetItem::Id(id(deck, r.src, f, what)?));
                } else if let Some((inst, label)) = lex::instance_label(f) {
                    items.push(SetItem::InstanceId(inst, label));
                } else if could_be_label(f) {
                    items.push(SetItem::Name(lex::squeeze(f).to_ascii_uppercase()));
                } else {
                    let k = ErrorKind::BadInteger { field: clip(f, QUOTE_MAX), context: format!("{what} id or set name") };
                    return Err(err(deck, r.src, k));
                }
            }
        }
    }
    Ok(items)
}

/// Whether a set member that is not an id may be a set name: quoted, or free of characters
/// no Abaqus or ccx label has (so that an included text file is not read as set names).
pub fn could_be_label(f: &str) -> bool {
    (f.len() >= 2 && f.starts_with('"') && f.ends_with('"'))
        || !f.chars().any(|c| {
            matches!(c, ':' | '/' | '\\' | '=' | '*' | '!' | '?' | '<' | '>' | '|' | ';' | '%' | '~' | '`' | '{' | '}' | '\'' | '"')
        })
}
