//! Lossless Abaqus/CalculiX keyword-deck (`.inp`) reading and writing, with a typed model
//! view, a flattened view (global ids, instance transforms applied) and coordinate editing.
//!
//! # Layers
//! * [`syntax`]: the concrete syntax tree. Every line keeps its exact bytes and line ending
//!   (LF, CRLF, none at EOF), so `write(parse(text)) == text` byte for byte
//!   ([`syntax::SourceFile::to_bytes`]). Lines are classified (keyword, Abaqus keyword
//!   continuation, data, `**` comment, blank) and grouped into keyword [`syntax::Block`]s;
//!   keyword and parameter names are upper-cased with blanks removed (`* End Step` →
//!   `ENDSTEP`, ` position tolerance=` → `POSITIONTOLERANCE`).
//! * [`parse`] / [`lex`] (nom): lines, keyword segments, Fortran numbers (`1.`, `.25`,
//!   `4217.E6`, `1.57d0`); the [`Dialect`] decides keyword-line continuation (Abaqus only) and
//!   whether a line over 256 characters is an error (Abaqus) or a warning (ccx).
//! * [`deck`] + [`include`]: the root file and its `*INCLUDE`s (relative to the including
//!   file's directory as Abaqus does — ccx uses its working directory instead), with cycle
//!   detection, a depth limit, refusal of absolute paths / files outside the root directory
//!   (unless [`ParseOptions::allow_include_outside`]; decided lexically and through symlinks
//!   before existence) and of directories, FIFOs and devices (checked with `metadata` before
//!   opening, so nothing blocks). [`Deck::read_order`] splices included lines in: a
//!   data-only include continues the block open at its `*INCLUDE`, as in ccx.
//! * [`model`]: the typed view per scope (top level, `*Part`, `*Instance`, `*Assembly`);
//!   [`flat`]: the flattened view; [`edit`]: coordinate edits; [`flatdeck`]: the flat
//!   model-definition deck; [`loaded::LoadedDeck`]: all of it behind one type.
//!
//! # Typical use (what the morph loop does)
//! ```
//! use std::path::Path;
//! use twinmorph_deck::{LoadedDeck, ParseOptions};
//!
//! let text = "*NODE, NSET=NALL\n1, 0., 0., 0.\n2, 1., 0., 0.\n3, 1., 1., 0.\n\
//!             *ELEMENT, TYPE=S3, ELSET=SKIN\n1, 1, 2, 3\n*STEP\n*STATIC\n*END STEP\n";
//! // From disk: LoadedDeck::load(path, &ParseOptions::default())
//! let mut d = LoadedDeck::from_bytes(Path::new("m.inp"), text.as_bytes(), &ParseOptions::default())?;
//! // (a) dense index i <-> global node id d.node_ids()[i], coordinates d.coords()[i]
//! assert_eq!(d.node_ids(), vec![1, 2, 3]);
//! // (b) new coordinates per global node id; only those coordinate fields change
//! d.set_coordinates(&[(3, [1.0, 1.0, 0.25])])?;
//! let files = d.write_files(); // (path, bytes) per file, root first: write them atomically
//! assert!(String::from_utf8(files[0].1.clone()).unwrap().contains("\n3, 1., 1., 0.25\n"));
//! // (c) flat model definition (no *STEP, includes inlined, parts flattened)
//! let (flat, not_carried) = d.flat_model_deck();
//! assert!(!flat.contains("*STEP") && flat.contains("3, 1., 1., 0.25") && not_carried.is_empty());
//! # Ok::<(), twinmorph_deck::DeckError>(())
//! ```
//!
//! Errors are [`DeckError`]s: an [`ErrorKind`] and, nearly always, the `file:line` it is
//! about; nothing panics on user input. Non-fatal findings are [`Warning`]s
//! ([`LoadedDeck::warnings`]).

pub mod deck;
pub mod edit;
pub mod error;
pub mod flat;
pub mod flatdeck;
pub mod include;
pub mod lex;
pub mod loaded;
pub mod model;
pub mod parameters;
pub mod parse;
pub mod syntax;
pub mod transform;

pub use deck::{DataLine, Deck, Include, LogicalBlock, ReadOrder, Scope, Stmt};
pub use error::{DeckError, ErrorKind, Location, Warning};
pub use loaded::LoadedDeck;
pub use parse::{Dialect, DialectGuess, ParseOptions};
pub use transform::Transform;
