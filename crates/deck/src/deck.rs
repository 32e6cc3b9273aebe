//! A whole deck: the root file and every file reached through `*INCLUDE`, each kept as its
//! own lossless [`SourceFile`], plus the document-order walk over all keyword blocks.

use crate::error::{DeckError, ErrorKind, Location, Warning};
use crate::include;
use crate::parse::{parse_source, ParseOptions};
use crate::syntax::{Block, SourceFile};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// One `*INCLUDE` edge: block `block` of file `from` includes file `to`.
#[derive(Debug, Clone, PartialEq)]
pub struct Include {
    pub from: usize,
    pub block: usize,
    pub to: usize,
    /// The `INPUT=` value as written (blanks outside quotes removed).
    pub spec: String,
}

/// A keyword block in document order: file index and block index in that file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Stmt {
    pub file: usize,
    pub block: usize,
}

/// Where a statement stands in the deck's structure.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scope {
    /// The model definition outside parts, the assembly and steps.
    TopLevel,
    /// Inside a `*Part` or the `*Assembly`, their bracket keywords included.
    InPart,
    /// Inside `*STEP … *END STEP`, both keywords included.
    InStep,
}

/// One data line: file index in [`Deck::files`] and 0-based line index in that file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct DataLine {
    pub file: usize,
    pub line: usize,
}

/// A keyword block with the data lines read for it, in order: its own, and those of
/// `*INCLUDE`s placed where its data continue (ccx and Abaqus splice included lines in).
#[derive(Debug, Clone, PartialEq)]
pub struct LogicalBlock {
    pub stmt: Stmt,
    pub data: Vec<DataLine>,
}

/// The deck as a reader sees it: keyword blocks in document order with their spliced data,
/// and the data lines no keyword block reads.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ReadOrder {
    pub blocks: Vec<LogicalBlock>,
    pub outside: Vec<DataLine>,
}

/// The parsed deck. `files[0]` is the root.
#[derive(Debug, Clone)]
pub struct Deck {
    pub files: Vec<SourceFile>,
    /// Canonical path of each file (`None` for a deck parsed from memory).
    pub canonical: Vec<Option<PathBuf>>,
    pub includes: Vec<Include>,
    pub warnings: Vec<Warning>,
    pub options: ParseOptions,
    /// Canonical directory of the root file (`None` from memory).
    pub root_dir: Option<PathBuf>,
}

impl Deck {
    /// Read the deck at `path`, following includes (see [`crate::include`] for the rules).
    pub fn load(path: &Path, opts: &ParseOptions) -> Result<Deck, DeckError> {
        let spec = path.display().to_string();
        let canonical = include::check_regular_file(&spec, path).map_err(|k| match k {
            ErrorKind::IncludeMissing { resolved, .. } => DeckError::bare(ErrorKind::Io(format!("{}: no such file", resolved.display()))),
            ErrorKind::IncludeNotAFile { resolved, what, .. } => {
                DeckError::bare(ErrorKind::Io(format!("{}: is a {what}, not a regular file", resolved.display())))
            }
            k => DeckError::bare(k),
        })?;
        let root_dir = canonical.parent().map(Path::to_path_buf).unwrap_or_default();
        let bytes = include::read(&canonical).map_err(DeckError::bare)?;
        let mut deck = Deck::empty(opts, Some(root_dir));
        let mut stack = vec![canonical.clone()];
        deck.add_file(path, Some(canonical), &bytes, &mut stack)?;
        deck.warn_outside();
        Ok(deck)
    }

    fn empty(opts: &ParseOptions, root_dir: Option<PathBuf>) -> Deck {
        Deck { files: Vec::new(), canonical: Vec::new(), includes: Vec::new(), warnings: Vec::new(), options: opts.clone(), root_dir }
    }

    /// Parse a single in-memory file named `name`; an `*INCLUDE` is an error.
    pub fn parse_bytes(name: &Path, bytes: &[u8], opts: &ParseOptions) -> Result<Deck, DeckError> {
        let mut deck = Deck::empty(opts, None);
        deck.add_file(name, None, bytes, &mut Vec::new())?;
        deck.warn_outside();
        Ok(deck)
    }

    /// One warning for the data lines no keyword block reads (ccx ignores them).
    fn warn_outside(&mut self) {
        let outside = self.read_order().outside;
        let Some(first) = outside.first() else { return };
        let n = outside.len();
        let message = if n == 1 {
            "data line outside any keyword block is ignored".to_string()
        } else {
            format!("{n} data lines outside any keyword block are ignored (this is the first)")
        };
        self.warnings.push(Warning { location: Some(self.location(first.file, first.line)), message });
    }

    fn add_file(&mut self, named: &Path, canonical: Option<PathBuf>, bytes: &[u8], stack: &mut Vec<PathBuf>) -> Result<usize, DeckError> {
        let (file, warnings) = parse_source(named, bytes, &self.options)?;
        self.warnings.extend(warnings);
        let index = self.files.len();
        let sites: Vec<(usize, Location, Option<String>)> = file
            .blocks
            .iter()
            .enumerate()
            .filter(|(_, b)| b.keyword.name == "INCLUDE")
            .map(|(bi, b)| {
                let loc = Location { file: named.to_path_buf(), line: b.line + 1 };
                (bi, loc, b.keyword.value("INPUT").map(str::to_string))
            })
            .collect();
        self.files.push(file);
        self.canonical.push(canonical);
        for (bi, site, spec) in sites {
            let spec = spec.ok_or_else(|| DeckError::at(site.clone(), ErrorKind::IncludeWithoutInput))?;
            let root = match &self.root_dir {
                Some(r) => r.clone(),
                None => return Err(DeckError::at(site, ErrorKind::IncludeInMemory { spec })),
            };
            let dir = self.canonical[index].as_deref().and_then(Path::parent).unwrap_or(&root).to_path_buf();
            let r = include::resolve_in(&spec, named, &dir, &root, self.options.allow_include_outside, &site)?;
            if let Some(pos) = stack.iter().position(|p| *p == r.canonical) {
                let mut chain: Vec<PathBuf> = stack[pos..].to_vec();
                chain.push(r.canonical.clone());
                return Err(DeckError::at(site, ErrorKind::IncludeCycle { chain }));
            }
            if stack.len() > self.options.max_include_depth {
                return Err(DeckError::at(site, ErrorKind::IncludeTooDeep { limit: self.options.max_include_depth }));
            }
            let to = match self.canonical.iter().position(|c| c.as_ref() == Some(&r.canonical)) {
                Some(existing) => existing,
                None => {
                    let bytes = include::read(&r.canonical).map_err(|k| DeckError::at(site.clone(), k))?;
                    stack.push(r.canonical.clone());
                    let to = self.add_file(&r.named, Some(r.canonical), &bytes, stack)?;
                    stack.pop();
                    to
                }
            };
            self.includes.push(Include { from: index, block: bi, to, spec });
        }
        Ok(index)
    }

    /// Every keyword block in document order, descending into includes at their place
    /// (the `*INCLUDE` blocks themselves are left out).
    pub fn statements(&self) -> Vec<Stmt> {
        let map: HashMap<(usize, usize), usize> = self.includes.iter().map(|i| ((i.from, i.block), i.to)).collect();
        let mut out = Vec::new();
        self.walk(0, &map, &mut out, 0);
        out
    }

    /// [`Deck::statements`], each with where it stands. The `*Part`/`*Assembly` bracket
    /// keywords count as inside; a part's scope wins over a step's.
    pub fn scoped_statements(&self) -> Vec<(Stmt, Scope)> {
        let (mut depth, mut in_step) = (0usize, false);
        let mut out = Vec::new();
        for st in self.statements() {
            let name = self.block(st).keyword.name.as_str();
            let bracket = matches!(name, "PART" | "ASSEMBLY" | "ENDPART" | "ENDASSEMBLY");
            match name {
                "PART" | "ASSEMBLY" => depth += 1,
                "STEP" => in_step = true,
                _ => {}
            }
            let scope = if depth > 0 || bracket {
                Scope::InPart
            } else if in_step {
                Scope::InStep
            } else {
                Scope::TopLevel
            };
            match name {
                "ENDPART" | "ENDASSEMBLY" => depth = depth.saturating_sub(1),
                "ENDSTEP" => in_step = false,
                _ => {}
            }
            out.push((st, scope));
        }
        out
    }

    fn walk(&self, file: usize, map: &HashMap<(usize, usize), usize>, out: &mut Vec<Stmt>, depth: usize) {
        if file >= self.files.len() || depth > self.options.max_include_depth + 1 {
            return;
        }
        for block in 0..self.files[file].blocks.len() {
            match map.get(&(file, block)) {
                Some(&to) => self.walk(to, map, out, depth + 1),
                None => out.push(Stmt { file, block }),
            }
        }
    }

    /// Every keyword block in document order with the data lines read for it: included
    /// files are spliced in at their `*INCLUDE`, so an included file's leading data lines
    /// (and data after an `*INCLUDE` line) continue the block open there.
    pub fn read_order(&self) -> ReadOrder {
        let map: HashMap<(usize, usize), usize> = self.includes.iter().map(|i| ((i.from, i.block), i.to)).collect();
        let mut out = ReadOrder::default();
        self.splice(0, &map, &mut out, 0);
        out
    }

    fn splice(&self, file: usize, map: &HashMap<(usize, usize), usize>, out: &mut ReadOrder, depth: usize) {
        if file >= self.files.len() || depth > self.options.max_include_depth + 1 {
            return;
        }
        let f = &self.files[file];
        let push = |out: &mut ReadOrder, line: usize| match out.blocks.last_mut() {
            Some(b) => b.data.push(DataLine { file, line }),
            None => out.outside.push(DataLine { file, line }),
        };
        for &li in &f.orphan_data {
            push(out, li);
        }
        for (block, b) in f.blocks.iter().enumerate() {
            match map.get(&(file, block)) {
                Some(&to) => self.splice(to, map, out, depth + 1),
                None => out.blocks.push(LogicalBlock { stmt: Stmt { file, block }, data: Vec::new() }),
            }
            for &li in &b.data {
                push(out, li);
            }
        }
    }

    pub fn block(&self, s: Stmt) -> &Block {
        &self.files[s.file].blocks[s.block]
    }

    /// `file:line` of line index `line` of file `file`.
    pub fn location(&self, file: usize, line: usize) -> Location {
        Location { file: self.files[file].path.clone(), line: line + 1 }
    }

    /// Path of file `i` relative to the root file's directory, when it lies inside it.
    pub fn relative_path(&self, i: usize) -> Option<PathBuf> {
        let root = self.root_dir.as_ref()?;
        let c = self.canonical.get(i)?.as_ref()?;
        c.strip_prefix(root).ok().map(Path::to_path_buf)
    }

    /// The bytes of every file, root first: `(path as named, bytes)`.
    pub fn write_files(&self) -> Vec<(PathBuf, Vec<u8>)> {
        self.files.iter().map(|f| (f.path.clone(), f.to_bytes())).collect()
    }

    /// Where each file goes when the deck is written as `root_out`: the root file to
    /// `root_out`, each include to the same place relative to `root_out`'s directory as it
    /// had relative to the root file's. Includes outside the root's directory (only with
    /// `allow_include_outside`) are not placed and are returned second, so that writing
    /// never touches files outside the output directory. A text operation: no model checks.
    pub fn files_for_output(&self, root_out: &Path) -> (Vec<(PathBuf, Vec<u8>)>, Vec<PathBuf>) {
        let out_dir = root_out.parent().unwrap_or(Path::new(""));
        let mut placed = Vec::new();
        let mut skipped = Vec::new();
        for (i, (path, bytes)) in self.write_files().into_iter().enumerate() {
            if i == 0 {
                placed.push((root_out.to_path_buf(), bytes));
            } else {
                match self.relative_path(i) {
                    Some(rel) => placed.push((out_dir.join(rel), bytes)),
                    None => skipped.push(path),
                }
            }
        }
        (placed, skipped)
    }
}
