//! Lexical pieces written with nom: physical lines, keyword-line segments, data fields and
//! Fortran-style numbers (`1.`, `.25`, `4217.E6`, `1.57d0`).

use crate::error::ErrorKind;
use crate::syntax::LineEnding;
use nom::branch::alt;
use nom::bytes::complete::{is_not, tag, take_till, take_while, take_while1};
use nom::character::complete::{char, one_of};
use nom::combinator::{opt, recognize};
use nom::multi::many0;
use nom::sequence::{delimited, preceded};
use nom::{IResult, Parser};

/// Split one physical line off `input`: (rest, (text without ending, ending)).
pub fn physical_line(input: &[u8]) -> IResult<&[u8], (&[u8], LineEnding)> {
    let (rest, text) = take_till(|b| b == b'\n').parse(input)?;
    let (rest, nl) = opt(tag(&b"\n"[..])).parse(rest)?;
    Ok(match (nl.is_some(), text.last()) {
        (true, Some(b'\r')) => (rest, (&text[..text.len() - 1], LineEnding::CrLf)),
        (true, _) => (rest, (text, LineEnding::Lf)),
        (false, _) => (rest, (text, LineEnding::None)),
    })
}

/// All physical lines of a file.
pub fn split_lines(mut input: &[u8]) -> Vec<(&[u8], LineEnding)> {
    let mut out = Vec::new();
    while !input.is_empty() {
        match physical_line(input) {
            Ok((rest, l)) => {
                out.push(l);
                input = rest;
            }
            Err(_) => break, // unreachable: take_till and opt never fail on non-empty input
        }
    }
    out
}

fn quoted(i: &str) -> IResult<&str, &str> {
    recognize(delimited(char('"'), opt(is_not("\"")), char('"'))).parse(i)
}

fn segment(i: &str) -> IResult<&str, &str> {
    recognize(many0(alt((quoted, is_not(",\""))))).parse(i)
}

/// Comma-separated segments of a keyword line body (after `*`), commas inside quotes kept.
pub fn keyword_segments(body: &str) -> Vec<&str> {
    let parsed: IResult<&str, (&str, Vec<&str>)> = (segment, many0(preceded(char(','), segment))).parse(body);
    match parsed {
        Ok((_, (first, rest))) => std::iter::once(first).chain(rest).collect(),
        Err(_) => vec![body],
    }
}

/// Remove blanks and TABs outside double quotes, and the quotes themselves.
pub fn squeeze(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    let mut in_quotes = false;
    for c in s.chars() {
        match c {
            '"' => in_quotes = !in_quotes,
            ' ' | '\t' if !in_quotes => {}
            c => out.push(c),
        }
    }
    out
}

pub fn is_blank(b: u8) -> bool {
    b == b' ' || b == b'\t'
}

/// Byte ranges of the comma-separated fields of a data line, trimmed of blanks/TABs.
pub fn field_spans(line: &[u8]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut start = 0;
    for i in 0..=line.len() {
        if i == line.len() || line[i] == b',' {
            let (mut a, mut b) = (start, i);
            while a < b && is_blank(line[a]) {
                a += 1;
            }
            while b > a && is_blank(line[b - 1]) {
                b -= 1;
            }
            out.push((a, b));
            start = i + 1;
        }
    }
    out
}

// `digit0`/`digit1` inside `recognize` mis-report the consumed length in nom 8.0.0
// (`recognize((digit1, opt((char('.'), digit0))))` on "0.25" gives "0."), so digits are
// matched with take_while.
fn digits0(i: &str) -> IResult<&str, &str> {
    take_while(|c: char| c.is_ascii_digit()).parse(i)
}
fn digits1(i: &str) -> IResult<&str, &str> {
    take_while1(|c: char| c.is_ascii_digit()).parse(i)
}

fn exponent(i: &str) -> IResult<&str, &str> {
    recognize((one_of("eEdD"), opt(one_of("+-")), digits1)).parse(i)
}

fn mantissa(i: &str) -> IResult<&str, &str> {
    alt((recognize((digits1, opt((char('.'), digits0)))), recognize((char('.'), digits1)))).parse(i)
}

/// A Fortran real: `[+-] (digits[.digits*] | .digits) [(e|E|d|D)[+-]digits]`.
pub fn fortran_real(i: &str) -> IResult<&str, &str> {
    recognize((opt(one_of("+-")), mantissa, opt(exponent))).parse(i)
}

fn integer(i: &str) -> IResult<&str, &str> {
    recognize((opt(one_of("+-")), take_while1(|c: char| c.is_ascii_digit()))).parse(i)
}

/// Parse a trimmed field as a real number; an empty field is 0 (Abaqus and ccx rule).
pub fn parse_real(field: &str) -> Result<f64, ErrorKind> {
    if field.is_empty() {
        return Ok(0.0);
    }
    if field.bytes().any(is_blank) {
        return Err(ErrorKind::BlankInNumber { field: field.to_string() });
    }
    match fortran_real(field) {
        Ok(("", text)) => {
            let t: String = text.chars().map(|c| if c == 'd' || c == 'D' { 'e' } else { c }).collect();
            t.parse::<f64>().map_err(|_| ErrorKind::BadNumber { field: field.to_string(), context: String::new() })
        }
        _ => Err(ErrorKind::BadNumber { field: field.to_string(), context: String::new() }),
    }
}

/// Parse a trimmed field as an integer (ids, DOFs, counts).
pub fn parse_int(field: &str) -> Result<i64, ErrorKind> {
    if field.bytes().any(is_blank) {
        return Err(ErrorKind::BlankInNumber { field: field.to_string() });
    }
    match integer(field) {
        Ok(("", t)) => t.parse::<i64>().map_err(|_| ErrorKind::BadInteger { field: field.to_string(), context: "too large".into() }),
        _ => Err(ErrorKind::BadInteger { field: field.to_string(), context: String::new() }),
    }
}

/// Whether a trimmed field looks like an integer (to tell ids from set names).
pub fn looks_integer(field: &str) -> bool {
    matches!(integer(field), Ok(("", _)))
}

/// An Abaqus instance-qualified label `INSTANCE.LABEL` (`Part-1-1.40`): the upper-cased
/// instance name and the label. A set name such as `Part-1-1.Set-2` is none.
pub fn instance_label(field: &str) -> Option<(String, i64)> {
    let (inst, label) = field.trim().rsplit_once('.')?;
    let inst = squeeze(inst);
    if !inst.starts_with(|c: char| c.is_ascii_alphabetic()) || !looks_integer(label.trim()) {
        return None;
    }
    Some((inst.to_ascii_uppercase(), label.trim().parse().ok()?))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn instance_labels_are_told_from_set_names_and_numbers() {
        assert_eq!(instance_label(" Part-1-1.40 "), Some(("PART-1-1".into(), 40)));
        assert_eq!(instance_label("wing_structure-1.1"), Some(("WING_STRUCTURE-1".into(), 1)));
        for not in ["Part-1-1.Set-2", "1.5", ".5", "Part-1-1.", "EDGE", "-1.2"] {
            assert_eq!(instance_label(not), None, "{not}");
        }
    }

    #[test]
    fn lines_keep_endings() {
        let l = split_lines(b"a\r\nb\n\nc");
        assert_eq!(
            l,
            vec![(&b"a"[..], LineEnding::CrLf), (&b"b"[..], LineEnding::Lf), (&b""[..], LineEnding::Lf), (&b"c"[..], LineEnding::None)]
        );
        assert!(split_lines(b"").is_empty());
    }

    #[test]
    fn fortran_numbers() {
        assert_eq!(parse_real("1.").unwrap(), 1.0);
        assert_eq!(parse_real(".25").unwrap(), 0.25);
        assert_eq!(parse_real("4217.E6").unwrap(), 4217.0e6);
        assert_eq!(parse_real("1.57d0").unwrap(), 1.57);
        assert_eq!(parse_real("-2.5D-3").unwrap(), -2.5e-3);
        assert_eq!(parse_real("+7").unwrap(), 7.0);
        assert_eq!(parse_real("").unwrap(), 0.0);
        assert!(matches!(parse_real("1 2.5"), Err(ErrorKind::BlankInNumber { .. })));
        assert!(matches!(parse_real("abc"), Err(ErrorKind::BadNumber { .. })));
        assert!(matches!(parse_real("1.2.3"), Err(ErrorKind::BadNumber { .. })));
        assert!(matches!(parse_real("nan"), Err(ErrorKind::BadNumber { .. })));
        assert!(matches!(parse_real("."), Err(ErrorKind::BadNumber { .. })));
        assert_eq!(parse_real("0.3333333333333333").unwrap(), 1.0 / 3.0);
        assert_eq!(parse_real("-12.5e+02").unwrap(), -1250.0);
    }

    #[test]
    fn integers() {
        assert_eq!(parse_int("42").unwrap(), 42);
        assert_eq!(parse_int("-3").unwrap(), -3);
        assert!(parse_int("4.").is_err());
        assert!(parse_int("99999999999999999999").is_err());
    }

    #[test]
    fn segments_respect_quotes() {
        assert_eq!(keyword_segments("NSET, NSET=\"a,b\", GENERATE"), vec!["NSET", " NSET=\"a,b\"", " GENERATE"]);
        assert_eq!(keyword_segments("STEP"), vec!["STEP"]);
        assert_eq!(keyword_segments("BOUNDARY,"), vec!["BOUNDARY", ""]);
        assert_eq!(squeeze(" position tolerance = 0.05"), "positiontolerance=0.05");
        assert_eq!(squeeze("\"my set\""), "my set");
    }

    #[test]
    fn fields() {
        let l = b" 1, 2.5 ,,\t3";
        let spans = field_spans(l);
        let f: Vec<&[u8]> = spans.iter().map(|&(a, b)| &l[a..b]).collect();
        assert_eq!(f, vec![&b"1"[..], b"2.5", b"", b"3"]);
    }
}
