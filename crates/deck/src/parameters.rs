//! Abaqus parametrized input: the `*PARAMETER` definitions (arithmetic on numbers and names)
//! and the deck as read with each `<name>` replaced by its value, line for line.

use crate::error::{DeckError, ErrorKind};
use crate::parse::parse_source;
use crate::syntax::LineKind;
use crate::Deck;
use std::collections::{HashMap, HashSet};

#[derive(Debug, Clone, PartialEq)]
enum Value {
    Int(i64),
    Real(f64),
    Text(String),
}

impl Value {
    fn real(&self) -> Option<f64> {
        match *self {
            Value::Int(i) => Some(i as f64),
            Value::Real(r) => Some(r),
            Value::Text(_) => None,
        }
    }

    /// As written into a field: a real in at most 18 characters, within ccx's 20.
    fn text(&self) -> String {
        match self {
            Value::Int(i) => i.to_string(),
            Value::Real(r) => {
                let s = format!("{r:?}");
                if s.len() <= 18 {
                    s
                } else {
                    format!("{r:.10e}")
                }
            }
            Value::Text(t) => t.clone(),
        }
    }
}

/// (file, line) pairs.
pub type LineSet = HashSet<(usize, usize)>;

/// The deck as read: every `<name>` of a keyword or data line replaced by the value of its
/// `*PARAMETER` definition, and the (file, line) of each line so changed. `None` for a deck
/// without `*PARAMETER`.
pub fn substituted(deck: &Deck) -> Result<Option<(Deck, LineSet)>, DeckError> {
    let blocks: Vec<_> = deck.statements().into_iter().filter(|s| deck.block(*s).keyword.name == "PARAMETER").collect();
    if blocks.is_empty() {
        return Ok(None);
    }
    let mut values = HashMap::new();
    let mut definitions = HashSet::new();
    for s in blocks {
        for &line in &deck.block(s).data {
            definitions.insert((s.file, line));
            let at = || deck.location(s.file, line);
            let text = deck.files[s.file].lines[line].as_str();
            let (name, value) = definition(text, &values).map_err(|m| DeckError::at(at(), ErrorKind::Invalid(m)))?;
            values.insert(name, value);
        }
    }
    // a *HEADING's lines are free text
    let headings: HashSet<(usize, usize)> = deck
        .files
        .iter()
        .enumerate()
        .flat_map(|(fi, f)| f.blocks.iter().filter(|b| b.keyword.name == "HEADING").flat_map(move |b| b.data.iter().map(move |&l| (fi, l))))
        .collect();
    let mut read = deck.clone();
    let mut changed = HashSet::new();
    for (fi, f) in deck.files.iter().enumerate() {
        let mut bytes = Vec::with_capacity(f.lines.len() * 40);
        for (li, l) in f.lines.iter().enumerate() {
            let reads = matches!(l.kind, LineKind::Keyword | LineKind::KeywordContinuation | LineKind::Data);
            let skip = definitions.contains(&(fi, li)) || headings.contains(&(fi, li));
            let text = if reads && !skip && l.text.contains(&b'<') {
                let t = replace_names(l.as_str(), &values).map_err(|m| DeckError::at(deck.location(fi, li), ErrorKind::Invalid(m)))?;
                changed.insert((fi, li));
                t.into_bytes()
            } else {
                l.text.clone()
            };
            bytes.extend_from_slice(&text);
            bytes.extend_from_slice(l.ending.as_bytes());
        }
        let (file, _) = parse_source(&f.path, &bytes, &deck.options)?;
        if file.blocks.len() != f.blocks.len() {
            let k = ErrorKind::Invalid("a parameter value changes where keywords begin (a value holds `*`)".into());
            return Err(DeckError::at(deck.location(fi, 0), k));
        }
        read.files[fi] = file;
    }
    Ok(Some((read, changed)))
}

/// `name = expression` (an optional `;` and `#` comment after it).
fn definition(line: &str, values: &HashMap<String, Value>) -> Result<(String, Value), String> {
    let line = line.split('#').next().unwrap_or("").trim().trim_end_matches(';').trim_end();
    let (name, expr) = line.split_once('=').ok_or_else(|| format!("`{line}` is not a parameter definition (name = expression)"))?;
    let name = name.trim();
    if !name.starts_with(|c: char| c.is_ascii_alphabetic() || c == '_') || !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
        return Err(format!("`{name}` is not a parameter name"));
    }
    let value = Expr { tokens: tokens(expr)?, at: 0, values }.whole()?;
    Ok((name.to_string(), value))
}

fn replace_names(line: &str, values: &HashMap<String, Value>) -> Result<String, String> {
    let mut out = String::with_capacity(line.len());
    let mut rest = line;
    while let Some(open) = rest.find('<') {
        out.push_str(&rest[..open]);
        let close =
            rest[open..].find('>').ok_or_else(|| format!("`{}` opens a parameter name with `<` and does not close it", rest.trim()))?;
        let name = &rest[open + 1..open + close];
        let v = values
            .get(name.trim())
            .ok_or_else(|| format!("parameter <{name}> is not defined by a *PARAMETER before it (names are case-sensitive)"))?;
        if matches!(v, Value::Text(t) if t.contains([',', '*'])) {
            return Err(format!("parameter <{name}> holds `,` or `*`, which would change the line's fields"));
        }
        out.push_str(&v.text());
        rest = &rest[open + close + 1..];
    }
    out.push_str(rest);
    Ok(out)
}

#[derive(Debug, Clone, PartialEq)]
enum Token {
    Num(Value),
    Name(String),
    Op(&'static str),
}

const SUPPORTED: &str = "numbers, quoted text, names defined before, + - * / ** and parentheses";

fn tokens(expr: &str) -> Result<Vec<Token>, String> {
    let b = expr.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        let c = b[i] as char;
        if c.is_ascii_whitespace() {
            i += 1;
        } else if c.is_ascii_digit() || (c == '.' && b.get(i + 1).is_some_and(u8::is_ascii_digit)) {
            let start = i;
            while i < b.len() && (b[i].is_ascii_digit() || b[i] == b'.') {
                i += 1;
            }
            if i < b.len() && matches!(b[i], b'e' | b'E') {
                i += 1;
                if i < b.len() && matches!(b[i], b'+' | b'-') {
                    i += 1;
                }
                while i < b.len() && b[i].is_ascii_digit() {
                    i += 1;
                }
            }
            let t = &expr[start..i];
            let v = match t.parse::<i64>() {
                Ok(n) => Value::Int(n),
                Err(_) => Value::Real(t.parse::<f64>().map_err(|_| format!("`{t}` is not a number"))?),
            };
            out.push(Token::Num(v));
        } else if c.is_ascii_alphabetic() || c == '_' {
            let start = i;
            while i < b.len() && (b[i].is_ascii_alphanumeric() || b[i] == b'_') {
                i += 1;
            }
            out.push(Token::Name(expr[start..i].to_string()));
        } else if c == '\'' || c == '"' {
            let end = expr[i + 1..].find(c).ok_or_else(|| format!("unclosed text in `{}`", expr.trim()))?;
            out.push(Token::Num(Value::Text(expr[i + 1..i + 1 + end].to_string())));
            i += end + 2;
        } else {
            let op = match (c, b.get(i + 1)) {
                ('*', Some(b'*')) => "**",
                ('+', _) => "+",
                ('-', _) => "-",
                ('*', _) => "*",
                ('/', _) => "/",
                ('(', _) => "(",
                (')', _) => ")",
                _ => return Err(format!("`{c}` in `{}`: a parameter expression is read with {SUPPORTED}", expr.trim())),
            };
            i += op.len();
            out.push(Token::Op(op));
        }
    }
    Ok(out)
}

/// A recursive-descent reading of Python's arithmetic: `**` binds tighter than unary minus,
/// `/` always gives a real, `+ - *` of integers stay integers.
struct Expr<'a> {
    tokens: Vec<Token>,
    at: usize,
    values: &'a HashMap<String, Value>,
}

impl Expr<'_> {
    fn whole(mut self) -> Result<Value, String> {
        let v = self.sum()?;
        match self.tokens.get(self.at) {
            None => Ok(v),
            Some(t) => Err(format!("unexpected {t:?} in a parameter expression; it is read with {SUPPORTED}")),
        }
    }

    fn eat(&mut self, op: &str) -> bool {
        let hit = matches!(self.tokens.get(self.at), Some(Token::Op(o)) if *o == op);
        self.at += usize::from(hit);
        hit
    }

    fn sum(&mut self) -> Result<Value, String> {
        let mut v = self.product()?;
        loop {
            if self.eat("+") {
                v = arith(&v, &self.product()?, "+")?;
            } else if self.eat("-") {
                v = arith(&v, &self.product()?, "-")?;
            } else {
                return Ok(v);
            }
        }
    }

    fn product(&mut self) -> Result<Value, String> {
        let mut v = self.unary()?;
        loop {
            if self.eat("*") {
                v = arith(&v, &self.unary()?, "*")?;
            } else if self.eat("/") {
                v = arith(&v, &self.unary()?, "/")?;
            } else {
                return Ok(v);
            }
        }
    }

    fn unary(&mut self) -> Result<Value, String> {
        if self.eat("-") {
            return arith(&Value::Int(0), &self.unary()?, "-");
        }
        if self.eat("+") {
            return self.unary();
        }
        let base = self.atom()?;
        if self.eat("**") {
            return arith(&base, &self.unary()?, "**");
        }
        Ok(base)
    }

    fn atom(&mut self) -> Result<Value, String> {
        let t = self.tokens.get(self.at).cloned();
        self.at += 1;
        match t {
            Some(Token::Num(v)) => Ok(v),
            Some(Token::Name(n)) => {
                if matches!(self.tokens.get(self.at), Some(Token::Op("("))) {
                    return Err(format!("`{n}(…)`: functions are not read; a parameter expression is read with {SUPPORTED}"));
                }
                self.values.get(&n).cloned().ok_or_else(|| format!("`{n}` is not a parameter defined before this line"))
            }
            Some(Token::Op("(")) => {
                let v = self.sum()?;
                if !self.eat(")") {
                    return Err("a `(` without its `)`".into());
                }
                Ok(v)
            }
            _ => Err(format!("an incomplete parameter expression; it is read with {SUPPORTED}")),
        }
    }
}

fn arith(a: &Value, b: &Value, op: &str) -> Result<Value, String> {
    if let (Value::Int(x), Value::Int(y)) = (a, b) {
        let int = match op {
            "+" => x.checked_add(*y),
            "-" => x.checked_sub(*y),
            "*" => x.checked_mul(*y),
            "**" => u32::try_from(*y).ok().and_then(|e| x.checked_pow(e)),
            _ => None,
        };
        if let Some(v) = int {
            return Ok(Value::Int(v));
        }
    }
    let (Some(x), Some(y)) = (a.real(), b.real()) else {
        return Err(format!("`{op}` of text: only numbers are computed"));
    };
    let v = match op {
        "+" => x + y,
        "-" => x - y,
        "*" => x * y,
        "/" if y == 0.0 => return Err("division by zero".into()),
        "/" => x / y,
        _ => x.powf(y),
    };
    if !v.is_finite() {
        return Err(format!("the value is not finite ({v})"));
    }
    Ok(Value::Real(v))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn eval(defs: &[&str]) -> Result<HashMap<String, Value>, String> {
        let mut values = HashMap::new();
        for d in defs {
            let (n, v) = definition(d, &values)?;
            values.insert(n, v);
        }
        Ok(values)
    }

    #[test]
    fn definitions_compute_as_python_does() {
        let v =
            eval(&["a = 100.0", "nu = 0.3", "b = a*(1.0-2.0*nu)/a;", "n = 10", "m = n*3 - 2**3", "c = -2**2", "d = 1/4", "s = 'STEEL'"])
                .unwrap();
        assert_eq!(v["b"], Value::Real(100.0 * (1.0 - 2.0 * 0.3) / 100.0));
        assert_eq!(v["m"], Value::Int(22));
        assert_eq!(v["c"], Value::Int(-4));
        assert_eq!(v["d"], Value::Real(0.25));
        assert_eq!(v["s"].text(), "STEEL");
        for r in [1.0 / 60.0, -1.0 / 60.0, -1.0e-300 / 3.0] {
            let t = Value::Real(r).text();
            assert!(t.len() <= 18 && (t.parse::<f64>().unwrap() - r).abs() <= 1e-10 * r.abs(), "{t}");
        }
    }

    #[test]
    fn what_is_not_arithmetic_is_refused_in_words() {
        for (bad, says) in [
            ("x = sqrt(2.)", "functions are not read"),
            ("x = y + 1", "`y` is not a parameter defined before"),
            ("x = 1 +", "incomplete"),
            ("x = (1", "without its `)`"),
            ("x = 1 % 2", "`%`"),
            ("x = 1/0", "division by zero"),
            ("2x = 1", "not a parameter name"),
        ] {
            let e = eval(&[bad]).unwrap_err();
            assert!(e.contains(says), "{bad}: {e}");
        }
    }

    #[test]
    fn names_in_angle_brackets_are_replaced() {
        let v = eval(&["E = 210000.", "n = 2"]).unwrap();
        assert_eq!(replace_names("<E>, 0.3, <n>", &v).unwrap(), "210000.0, 0.3, 2");
        assert!(replace_names("<e>, 0.3", &v).unwrap_err().contains("<e> is not defined"));
        assert!(replace_names("<E, 0.3", &v).unwrap_err().contains("does not close"));
    }
}
