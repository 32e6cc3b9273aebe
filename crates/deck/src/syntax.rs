//! The concrete syntax tree of one deck file: every line with its exact bytes and line
//! ending, classified, and grouped into keyword blocks. Writing it back is concatenation.

use std::path::PathBuf;

/// How a line ends. `None` only for the last line of a file without a final newline.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LineEnding {
    Lf,
    CrLf,
    None,
}

impl LineEnding {
    pub fn as_bytes(self) -> &'static [u8] {
        match self {
            LineEnding::Lf => b"\n",
            LineEnding::CrLf => b"\r\n",
            LineEnding::None => b"",
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LineKind {
    /// Only blanks/TABs (or nothing).
    Blank,
    /// Starts with `**` (after optional blanks/TABs).
    Comment,
    /// Starts with a single `*` (after optional blanks/TABs, as ccx and Abaqus accept).
    Keyword,
    /// A keyword line continued from the previous line (Abaqus dialect: previous ended in `,`).
    KeywordContinuation,
    /// Anything else.
    Data,
}

/// One physical line: its bytes without the line ending, and the ending.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Line {
    pub text: Vec<u8>,
    pub ending: LineEnding,
    pub kind: LineKind,
}

impl Line {
    /// The text as `&str`; keyword and data lines are checked to be ASCII when parsed, other
    /// lines may not be UTF-8 and then give `""`.
    pub fn as_str(&self) -> &str {
        std::str::from_utf8(&self.text).unwrap_or("")
    }
}

/// One keyword parameter, e.g. ` position tolerance=0.05`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Param {
    /// Upper-cased, blanks removed: `POSITIONTOLERANCE`.
    pub name: String,
    /// Blanks outside quotes removed, quotes stripped, case kept: `0.05`.
    pub value: Option<String>,
    /// The segment between commas as written (without the commas).
    pub raw: String,
}

/// A keyword with its parameters.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Keyword {
    /// Upper-cased, blanks removed: `* End Step` → `ENDSTEP`.
    pub name: String,
    /// The name as written, between `*` and the first comma.
    pub raw_name: String,
    pub params: Vec<Param>,
}

impl Keyword {
    /// The parameter `name` (given upper-case, without blanks).
    pub fn param(&self, name: &str) -> Option<&Param> {
        self.params.iter().find(|p| p.name == name)
    }
    /// The value of parameter `name`, if it has one.
    pub fn value(&self, name: &str) -> Option<&str> {
        self.param(name).and_then(|p| p.value.as_deref())
    }
    /// Whether parameter `name` is present (with or without value).
    pub fn has(&self, name: &str) -> bool {
        self.param(name).is_some()
    }
    /// `GENERATE` of a `*NSET`/`*ELSET`. Abaqus reads a parameter from any abbreviation that
    /// no other parameter of the keyword shares (`GEN`); ccx reads it spelled out.
    pub fn generates(&self, dialect: crate::Dialect) -> bool {
        self.has("GENERATE")
            || dialect == crate::Dialect::Abaqus
                && self.params.iter().any(|p| p.value.is_none() && !p.name.is_empty() && "GENERATE".starts_with(p.name.as_str()))
    }
    /// The name for people: as written, upper-cased, blank runs collapsed to one space
    /// (`* Solid  section` → `SOLID SECTION`), where [`Self::name`] drops them.
    pub fn display_name(&self) -> String {
        self.raw_name.split([' ', '\t']).filter(|w| !w.is_empty()).collect::<Vec<_>>().join(" ").to_ascii_uppercase()
    }
}

/// A keyword and the data lines that follow it up to the next keyword.
#[derive(Debug, Clone, PartialEq)]
pub struct Block {
    pub keyword: Keyword,
    /// Index of the keyword's first line in [`SourceFile::lines`].
    pub line: usize,
    /// Number of physical keyword lines (more than 1 with Abaqus continuation).
    pub keyword_lines: usize,
    /// Indices of the data lines in this file (comments and blank lines in between are
    /// skipped); [`crate::Deck::read_order`] adds those spliced in by `*INCLUDE`s.
    pub data: Vec<usize>,
}

/// One parsed file.
#[derive(Debug, Clone, PartialEq)]
pub struct SourceFile {
    /// The path as named: the root path given by the caller, or the include's resolved path.
    pub path: PathBuf,
    pub lines: Vec<Line>,
    pub blocks: Vec<Block>,
    /// Data lines before the first keyword: in an included file they continue the block open
    /// at the `*INCLUDE`; elsewhere ccx ignores them (a warning).
    pub orphan_data: Vec<usize>,
    /// The file began with a UTF-8 byte-order mark (kept out of line 1, written back).
    pub bom: bool,
}

/// The UTF-8 byte-order mark some Windows editors put at the start of a file.
pub const UTF8_BOM: &[u8] = b"\xEF\xBB\xBF";

impl SourceFile {
    /// The file's bytes: exactly the input unless lines were edited.
    pub fn to_bytes(&self) -> Vec<u8> {
        let len: usize = self.lines.iter().map(|l| l.text.len() + 2).sum();
        let mut out = Vec::with_capacity(len + 3);
        if self.bom {
            out.extend_from_slice(UTF8_BOM);
        }
        for l in &self.lines {
            out.extend_from_slice(&l.text);
            out.extend_from_slice(l.ending.as_bytes());
        }
        out
    }

    /// 1-based line number of line index `i`.
    pub fn line_number(i: usize) -> usize {
        i + 1
    }
}
