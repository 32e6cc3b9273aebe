//! From the bytes of one file to its [`SourceFile`]: classify lines, check the lexical rules
//! of the dialect (line length, ASCII), group keyword lines and their data into blocks.

use crate::error::{DeckError, ErrorKind, Location, Warning};
use crate::lex;
use crate::syntax::{Block, Keyword, Line, LineKind, Param, SourceFile};
use std::path::Path;

/// Which program's input rules apply where ccx and Abaqus differ.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Dialect {
    /// CalculiX: a keyword line ending in `,` does **not** continue (data follows);
    /// lines over 256 characters are a warning.
    #[default]
    Calculix,
    /// Abaqus: a keyword line ending in `,` continues on the next line; lines over 256
    /// characters are an error.
    Abaqus,
}

/// The dialect chosen for a deck, and why (printed to the user).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DialectGuess {
    pub dialect: Dialect,
    pub reason: String,
}

impl Dialect {
    /// Guesses which program a deck's root file was written for. Parts, `*PARAMETER` and mesh
    /// generation are Abaqus-only, as is a keyword line continued by a trailing comma; then
    /// export comments decide.
    pub fn detect(bytes: &[u8]) -> DialectGuess {
        let guess = |dialect, reason: String| DialectGuess { dialect, reason };
        let lines = lex::split_lines(bytes);
        let mut from_comment: Option<DialectGuess> = None;
        for (i, (text, _)) in lines.iter().enumerate() {
            let line = i + 1;
            match classify(text, false) {
                LineKind::Keyword => {
                    let s = std::str::from_utf8(text).unwrap_or("").trim_start_matches([' ', '\t']);
                    let k = parse_keyword(&s[1..]);
                    if matches!(k.name.as_str(), "PART" | "ASSEMBLY" | "INSTANCE") {
                        return guess(Dialect::Abaqus, format!("line {line}: *{} (CalculiX has no parts)", k.raw_name.trim()));
                    }
                    if k.name == "PARAMETER" {
                        return guess(Dialect::Abaqus, format!("line {line}: *{} (CalculiX has no parametrized input)", k.raw_name.trim()));
                    }
                    if matches!(k.name.as_str(), "NGEN" | "NFILL" | "ELGEN" | "NCOPY" | "ELCOPY") {
                        return guess(Dialect::Abaqus, format!("line {line}: *{} (CalculiX has no mesh generation)", k.raw_name.trim()));
                    }
                    let next = lines.get(i + 1).map(|(t, _)| *t).unwrap_or_default();
                    if ends_with_comma(text) && !matches!(k.name.as_str(), "HEADING" | "PARAMETER") && continues_parameters(next) {
                        return guess(Dialect::Abaqus, format!("line {line}: a keyword line continued on the next line"));
                    }
                }
                LineKind::Comment if from_comment.is_none() => from_comment = comment_dialect(text, line),
                _ => {}
            }
        }
        from_comment.unwrap_or_else(|| guess(Dialect::Calculix, "no Abaqus-only syntax; both programs read it alike".into()))
    }
}

/// `NAME=…` parameter text: what a continued keyword line holds; data lines hold no `=`.
fn continues_parameters(next: &[u8]) -> bool {
    let t = String::from_utf8_lossy(next);
    let name = t.split(',').next().unwrap_or("").split_once('=').map(|(n, _)| n.trim());
    name.is_some_and(|n| {
        n.chars().next().is_some_and(|c| c.is_ascii_alphabetic()) && n.chars().all(|c| c.is_ascii_alphanumeric() || c == ' ' || c == '_')
    })
}

fn comment_dialect(text: &[u8], line: usize) -> Option<DialectGuess> {
    let t = String::from_utf8_lossy(text).to_ascii_lowercase();
    let says = |dialect, who: &str| Some(DialectGuess { dialect, reason: format!("line {line}: a comment names {who}") });
    if ["freecad", "prepomax", "calculix", "cgx"].iter().any(|m| t.contains(m)) {
        says(Dialect::Calculix, "a CalculiX tool")
    } else if t.contains("abaqus") {
        says(Dialect::Abaqus, "Abaqus")
    } else {
        None
    }
}

/// Options of reading a deck.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ParseOptions {
    pub dialect: Dialect,
    /// Permit `*INCLUDE` of absolute paths and of files outside the root file's directory.
    pub allow_include_outside: bool,
    /// Maximum `*INCLUDE` nesting depth (the root file is depth 0).
    pub max_include_depth: usize,
}

impl Default for ParseOptions {
    fn default() -> Self {
        ParseOptions { dialect: Dialect::Calculix, allow_include_outside: false, max_include_depth: 16 }
    }
}

/// Abaqus' documented limit for an input line.
pub const MAX_LINE: usize = 256;

/// Parse one file's bytes. `path` is used for messages and kept in the result.
pub fn parse_source(path: &Path, bytes: &[u8], opts: &ParseOptions) -> Result<(SourceFile, Vec<Warning>), DeckError> {
    let loc = |i: usize| Location { file: path.to_path_buf(), line: i + 1 };
    let mut warnings = Vec::new();
    let bom = bytes.starts_with(crate::syntax::UTF8_BOM);
    let bytes = if bom { &bytes[crate::syntax::UTF8_BOM.len()..] } else { bytes };
    let raw = lex::split_lines(bytes);
    let mut lines = Vec::with_capacity(raw.len());
    let mut blocks: Vec<Block> = Vec::new();
    let mut orphan_data = Vec::new();
    let mut in_heading = false;
    let mut continuing = false; // previous keyword line ended with ',' (Abaqus)
    for (i, (text, ending)) in raw.into_iter().enumerate() {
        let kind = classify(text, continuing);
        if text.len() > MAX_LINE && kind != LineKind::Comment {
            let k = ErrorKind::LineTooLong { len: text.len(), limit: MAX_LINE };
            match opts.dialect {
                Dialect::Abaqus => return Err(DeckError::at(loc(i), k)),
                Dialect::Calculix => warnings.push(Warning { location: Some(loc(i)), message: k.to_string() }),
            }
        }
        let free_text = kind == LineKind::Comment || (kind == LineKind::Data && in_heading);
        if !free_text {
            if let Some(col) = text.iter().position(|b| !b.is_ascii()) {
                return Err(DeckError::at(loc(i), ErrorKind::NonAscii { byte: text[col], column: col + 1 }));
            }
        }
        match kind {
            LineKind::Keyword => {
                let s = std::str::from_utf8(text).unwrap_or("").trim_start_matches([' ', '\t']);
                let keyword = parse_keyword(&s[1..]);
                in_heading = keyword.name == "HEADING";
                blocks.push(Block { keyword, line: i, keyword_lines: 1, data: Vec::new() });
            }
            LineKind::KeywordContinuation => {
                let s = std::str::from_utf8(text).unwrap_or("");
                if let Some(b) = blocks.last_mut() {
                    b.keyword_lines += 1;
                    let more = parse_params(lex::keyword_segments(s).into_iter());
                    b.keyword.params.extend(more);
                }
            }
            LineKind::Data => match blocks.last_mut() {
                Some(b) => b.data.push(i),
                None => orphan_data.push(i),
            },
            LineKind::Blank | LineKind::Comment => {}
        }
        if matches!(kind, LineKind::Keyword | LineKind::KeywordContinuation) {
            continuing = opts.dialect == Dialect::Abaqus && ends_with_comma(text);
        }
        lines.push(Line { text: text.to_vec(), ending, kind });
    }
    if continuing {
        return Err(DeckError::at(loc(lines.len().saturating_sub(1)), ErrorKind::EofInContinuation));
    }
    // Data before the first keyword is reported by the deck: in an included file it may
    // continue the block open at the *INCLUDE.
    Ok((SourceFile { path: path.to_path_buf(), lines, blocks, orphan_data, bom }, warnings))
}

fn classify(text: &[u8], continuing: bool) -> LineKind {
    // ccx 2.20 and Abaqus accept keyword (and comment) lines indented with blanks or TABs.
    let t = &text[text.iter().take_while(|&&b| lex::is_blank(b)).count()..];
    if t.starts_with(b"**") {
        LineKind::Comment
    } else if t.first() == Some(&b'*') {
        LineKind::Keyword
    } else if text.iter().all(|&b| lex::is_blank(b)) {
        LineKind::Blank
    } else if continuing {
        LineKind::KeywordContinuation
    } else {
        LineKind::Data
    }
}

fn ends_with_comma(text: &[u8]) -> bool {
    text.iter().rev().find(|&&b| !lex::is_blank(b)) == Some(&b',')
}

/// Parse a keyword line body (after the `*`).
pub fn parse_keyword(body: &str) -> Keyword {
    let mut segs = lex::keyword_segments(body).into_iter();
    let raw_name = segs.next().unwrap_or("").to_string();
    let name = lex::squeeze(&raw_name).to_ascii_uppercase();
    Keyword { name, raw_name, params: parse_params(segs) }
}

fn parse_params<'a>(segs: impl Iterator<Item = &'a str>) -> Vec<Param> {
    segs.filter(|s| !s.trim().is_empty())
        .map(|seg| {
            let (n, v) = match seg.find('=') {
                Some(k) => (&seg[..k], Some(&seg[k + 1..])),
                None => (seg, None),
            };
            Param { name: lex::squeeze(n).to_ascii_uppercase(), value: v.map(lex::squeeze), raw: seg.to_string() }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dialect_is_detected_from_parts_continuations_and_export_comments() {
        let d = |t: &str| Dialect::detect(t.as_bytes());
        assert_eq!(d("*NODE\n1, 0., 0., 0.\n").dialect, Dialect::Calculix);
        let g = d("*Heading\n** Job name: a Model name: b\n*Part, name=P\n*Node\n");
        assert_eq!((g.dialect, g.reason.starts_with("line 3: *Part")), (Dialect::Abaqus, true), "{}", g.reason);
        assert_eq!(d("*ELEMENT, TYPE=S4R,\n  ELSET=PLATE\n1, 1, 2, 3, 4\n").dialect, Dialect::Abaqus);
        assert_eq!(d("*NSET, NSET=A,\nB, C\n").dialect, Dialect::Calculix, "set names are data");
        assert_eq!(d("** written by FreeCAD\n** abaqus-like\n*NODE\n").dialect, Dialect::Calculix);
        assert_eq!(d("** Generated by: Abaqus/CAE 2021\n*NODE\n").dialect, Dialect::Abaqus);
        assert_eq!(d("   *Instance, name=I, part=P\n").dialect, Dialect::Abaqus);
    }

    fn parse(s: &str, dialect: Dialect) -> Result<SourceFile, DeckError> {
        let o = ParseOptions { dialect, ..Default::default() };
        parse_source(Path::new("t.inp"), s.as_bytes(), &o).map(|r| r.0)
    }

    #[test]
    fn blocks_and_params() {
        let f = parse("** c\n* Node File , OUTPUT = 2D\nU\n\n*end step\n", Dialect::Calculix).unwrap();
        assert_eq!(f.blocks.len(), 2);
        assert_eq!(f.blocks[0].keyword.name, "NODEFILE");
        assert_eq!(f.blocks[0].keyword.value("OUTPUT"), Some("2D"));
        assert_eq!(f.blocks[0].data, vec![2]);
        assert_eq!(f.blocks[1].keyword.name, "ENDSTEP");
        assert_eq!(f.to_bytes(), b"** c\n* Node File , OUTPUT = 2D\nU\n\n*end step\n");
    }

    #[test]
    fn continuation_is_a_dialect_option() {
        let deck = "*NODE PRINT, NSET=N,\nGLOBAL=YES\nU\n";
        let ccx = parse(deck, Dialect::Calculix).unwrap();
        assert_eq!(ccx.blocks[0].data.len(), 2);
        let abq = parse(deck, Dialect::Abaqus).unwrap();
        assert_eq!(abq.blocks[0].data, vec![2]);
        assert_eq!(abq.blocks[0].keyword.value("GLOBAL"), Some("YES"));
        assert_eq!(abq.blocks[0].keyword_lines, 2);
        let e = parse("*NODE PRINT, NSET=N,\n", Dialect::Abaqus).unwrap_err();
        assert_eq!(e.kind, ErrorKind::EofInContinuation);
        assert_eq!(e.to_string(), "t.inp:1: end of file inside a record continued with a trailing `,`");
    }

    #[test]
    fn long_lines_and_non_ascii() {
        let long = format!("*NODE\n1,{}\n", "0".repeat(300));
        assert!(matches!(parse(&long, Dialect::Abaqus).unwrap_err().kind, ErrorKind::LineTooLong { len: 302, .. }));
        let o = ParseOptions::default();
        let (_, w) = parse_source(Path::new("t.inp"), long.as_bytes(), &o).unwrap();
        assert_eq!(w.len(), 1);
        assert!(w[0].to_string().starts_with("t.inp:2: line has 302 characters"));
        let e = parse("*NODE\n1, 0.0, 1.0, 2.0\u{a0}\n", Dialect::Calculix).unwrap_err();
        assert_eq!(e.location.unwrap().line, 2);
        assert!(matches!(e.kind, ErrorKind::NonAscii { byte: 0xC2, column: 17 }));
        assert!(parse("** Hüeber\n*HEADING\nMüller\n", Dialect::Calculix).is_ok());
    }

    #[test]
    fn indented_keyword_lines_are_keywords_and_indented_double_stars_comments() {
        let text = "*NSET, NSET=A\n1, 2\n *BOUNDARY\nA, 1\n\t*End  Step\n  ** note\n";
        let f = parse(text, Dialect::Calculix).unwrap();
        let names: Vec<&str> = f.blocks.iter().map(|b| b.keyword.name.as_str()).collect();
        assert_eq!(names, ["NSET", "BOUNDARY", "ENDSTEP"]);
        assert_eq!(f.blocks[0].data, vec![1]);
        assert_eq!(f.blocks[1].keyword.raw_name, "BOUNDARY");
        assert_eq!(f.lines[5].kind, LineKind::Comment);
        assert_eq!(f.to_bytes(), text.as_bytes());
    }

    #[test]
    fn byte_order_mark_is_skipped_and_written_back() {
        let text = b"\xEF\xBB\xBF*NODE\r\n1, 0.0, 1.0, 2.0\r\n";
        let (f, w) = parse_source(Path::new("t.inp"), text, &ParseOptions::default()).unwrap();
        assert!(w.is_empty() && f.bom);
        assert_eq!(f.blocks[0].keyword.name, "NODE");
        assert_eq!(f.to_bytes(), text.to_vec());
    }
}
