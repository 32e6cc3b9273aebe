//! Errors and warnings of deck reading and editing. Every error carries the `file:line` it
//! is about (when there is one) and says what is wrong in words a deck author understands.

use std::fmt;
use std::path::PathBuf;

/// A position in a deck: the file as it was named (root path or include path) and a 1-based line.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct Location {
    pub file: PathBuf,
    pub line: usize,
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}", self.file.display(), self.line)
    }
}

/// What is wrong, independent of where.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ErrorKind {
    #[error("no nodes: the deck defines no *NODE data (empty or comments only)")]
    NoNodes,
    #[error("line has {len} characters, more than the {limit} that Abaqus accepts")]
    LineTooLong { len: usize, limit: usize },
    #[error("non-ASCII byte 0x{byte:02X} at column {column} (only comments and *HEADING text may contain non-ASCII characters)")]
    NonAscii { byte: u8, column: usize },
    #[error("blank inside the number `{field}` (a missing comma?)")]
    BlankInNumber { field: String },
    #[error("`{field}` is not a number{}", context_suffix(.context))]
    BadNumber { field: String, context: String },
    #[error("`{field}` is not an integer id{}", context_suffix(.context))]
    BadInteger { field: String, context: String },
    #[error("duplicate node id {id} (first defined at {first})")]
    DuplicateNode { id: i64, first: Location },
    #[error("duplicate element id {id} (first defined at {first})")]
    DuplicateElement { id: i64, first: Location },
    #[error("element {element} references undefined node {node}")]
    UndefinedNode { element: i64, node: i64 },
    #[error("element {element} of type {type_name} has {got} nodes, expected {expected}")]
    WrongNodeCount { element: i64, type_name: String, expected: usize, got: usize },
    #[error("{what} id {id} is out of range (must be 1..=2147483647)")]
    IdOutOfRange { what: &'static str, id: i64 },
    #[error("GENERATE with increment {step} (must be positive)")]
    GenerateStep { step: i64 },
    #[error("GENERATE range {start}..{end} by {step} has {count} members, more than the limit {limit}")]
    GenerateTooLarge { start: i64, end: i64, step: i64, count: u64, limit: u64 },
    #[error("GENERATE range ends ({end}) before it starts ({start})")]
    GenerateBackwards { start: i64, end: i64 },
    #[error("end of file inside a record continued with a trailing `,`")]
    EofInContinuation,
    #[error("record continued with a trailing `,` but the next line is a keyword")]
    KeywordInContinuation,
    #[error("*INCLUDE cycle: {}", .chain.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(" -> "))]
    IncludeCycle { chain: Vec<PathBuf> },
    #[error("*INCLUDE nesting deeper than {limit}")]
    IncludeTooDeep { limit: usize },
    #[error("*INCLUDE of `{spec}` ({resolved}) leaves the model directory {root}; pass --allow-include-outside to permit it")]
    IncludeOutsideRoot { spec: String, resolved: PathBuf, root: PathBuf },
    #[error("*INCLUDE of `{spec}` is an absolute path; pass --allow-include-outside to permit it")]
    IncludeAbsolute { spec: String },
    #[error("*INCLUDE of `{spec}` ({resolved}) is a {what}, not a regular file")]
    IncludeNotAFile { spec: String, resolved: PathBuf, what: &'static str },
    #[error("*INCLUDE file `{spec}` not found (looked for {resolved})")]
    IncludeMissing { spec: String, resolved: PathBuf },
    #[error("*INCLUDE without INPUT=")]
    IncludeWithoutInput,
    #[error("*INCLUDE is not possible in a deck read from memory (`{spec}`)")]
    IncludeInMemory { spec: String },
    #[error("*{keyword}, INPUT= (data from a side file) is not supported; inline the data or use *INCLUDE")]
    InputParamUnsupported { keyword: String },
    #[error("cannot read: {0}")]
    Io(String),
    #[error("{0}")]
    Invalid(String),
    #[error("part {part} is used by {count} instances ({instances}); its node coordinates cannot be edited per instance (write the deck flattened instead)")]
    SharedPart { part: String, count: usize, instances: String },
    #[error("node {0} is not in the deck")]
    UnknownNode(i64),
    #[error("coordinate of node {id} is not finite ({value})")]
    NonFinite { id: i64, value: f64 },
    #[error("`{field}` is not a finite number{}", context_suffix(.context))]
    NumberNotFinite { field: String, context: String },
    #[error("*NODE, SYSTEM={system} ({}) is not supported: the coordinates would be read as Cartesian; write them in Cartesian axes (SYSTEM=R)", system_name(.system))]
    NodeSystem { system: String },
    #[error("*SYSTEM (a local coordinate system for the *NODE data that follow, here the block at {node_block}) is not supported: the coordinates would be read in global axes; write them in global axes")]
    LocalSystem { node_block: Location },
    #[error("{what} {id} is defined again (earlier at {first}); with no *Assembly every part is read as instanced once, so labels must not repeat across parts (or between a part and the top level)")]
    UninstancedPartLabel { what: &'static str, id: i64, first: Location },
    #[error("data line outside any keyword block in an *INCLUDE file (is it a deck?): `{line}`")]
    NotDeckText { line: String },
}

fn system_name(s: &str) -> &'static str {
    match s {
        "C" => "cylindrical",
        "S" => "spherical",
        _ => "unknown system",
    }
}

/// At most `max` characters of `s` (an ellipsis marks the cut): messages quote lines of
/// files that may not be decks at all, and must not echo them whole.
pub fn clip(s: &str, max: usize) -> String {
    match s.char_indices().nth(max) {
        Some((i, _)) => format!("{}…", &s[..i]),
        None => s.to_string(),
    }
}

/// How much of a line or field an error message quotes.
pub const QUOTE_MAX: usize = 60;

fn context_suffix(c: &str) -> String {
    if c.is_empty() {
        String::new()
    } else {
        format!(" ({c})")
    }
}

/// A deck error: what and (usually) where.
#[derive(Debug, Clone, PartialEq)]
pub struct DeckError {
    pub location: Option<Location>,
    pub kind: ErrorKind,
}

impl DeckError {
    pub fn at(location: Location, kind: ErrorKind) -> Self {
        DeckError { location: Some(location), kind }
    }
    pub fn bare(kind: ErrorKind) -> Self {
        DeckError { location: None, kind }
    }
}

impl fmt::Display for DeckError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.location {
            Some(l) => write!(f, "{l}: {}", self.kind),
            None => write!(f, "{}", self.kind),
        }
    }
}

impl std::error::Error for DeckError {}

/// A problem that does not stop reading (unknown element type, long line under ccx …).
#[derive(Debug, Clone, PartialEq)]
pub struct Warning {
    pub location: Option<Location>,
    pub message: String,
}

impl fmt::Display for Warning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.location {
            Some(l) => write!(f, "{l}: {}", self.message),
            None => write!(f, "{}", self.message),
        }
    }
}
