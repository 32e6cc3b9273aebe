//! The one-stop API: a deck read from disk (or memory) together with its typed and flattened
//! views, coordinate editing, writing back, and the flat model-definition deck.

use crate::edit;
use crate::error::{DeckError, ErrorKind, Location, Warning};
use crate::flat::{flatten, FlatModel};
use crate::flatdeck;
use crate::model::{build_model, Model};
use crate::parse::ParseOptions;
use crate::Deck;
use std::path::{Path, PathBuf};

/// A deck with its typed model and its flattened model, kept consistent by the methods.
#[derive(Debug, Clone)]
pub struct LoadedDeck {
    pub deck: Deck,
    pub model: Model,
    pub flat: FlatModel,
    /// A parametrized deck as read (`*PARAMETER` values in place), from which `model` and
    /// `flat` are built and flat decks are written; `deck` keeps the text as written.
    read: Option<Parametrized>,
}

#[derive(Debug, Clone)]
struct Parametrized {
    deck: Deck,
    /// (file, line) of the lines whose `<name>`s were replaced.
    lines: crate::parameters::LineSet,
}

impl LoadedDeck {
    /// Read `path` and its includes, build the typed and flat views.
    pub fn load(path: &Path, opts: &ParseOptions) -> Result<LoadedDeck, DeckError> {
        Self::from_deck(Deck::load(path, opts)?)
    }

    /// The same from one in-memory file (an `*INCLUDE` is an error).
    pub fn from_bytes(name: &Path, bytes: &[u8], opts: &ParseOptions) -> Result<LoadedDeck, DeckError> {
        Self::from_deck(Deck::parse_bytes(name, bytes, opts)?)
    }

    pub fn from_deck(deck: Deck) -> Result<LoadedDeck, DeckError> {
        let read = crate::parameters::substituted(&deck)?.map(|(deck, lines)| Parametrized { deck, lines });
        let as_read = read.as_ref().map_or(&deck, |p| &p.deck);
        let model = build_model(as_read)?;
        let flat = flatten(as_read, &model)?;
        if flat.nodes.is_empty() {
            let last = deck.files[0].lines.len().max(1);
            return Err(DeckError::at(Location { file: deck.files[0].path.clone(), line: last }, ErrorKind::NoNodes));
        }
        Ok(LoadedDeck { deck, model, flat, read })
    }

    /// Whether the deck uses Abaqus `*PARAMETER` input.
    pub fn is_parametrized(&self) -> bool {
        self.read.is_some()
    }

    /// The deck as solvers read it: with `*PARAMETER` values in place.
    pub fn deck_as_read(&self) -> &Deck {
        self.read.as_ref().map_or(&self.deck, |p| &p.deck)
    }

    /// Coordinates edited in the deck as written and in the deck as read alike; a node whose
    /// line takes a parameter's value is not edited.
    fn edit(&mut self, coords: &[(i64, [f64; 3])], digits: Option<usize>) -> Result<usize, DeckError> {
        let Some(p) = &mut self.read else {
            return edit::set_coordinates_rounded(&mut self.deck, &self.model, &mut self.flat, coords, digits);
        };
        for &(id, xyz) in coords {
            let Some(n) = self.flat.node_index.get(&id).map(|&i| &self.flat.nodes[i]) else { continue };
            if n.xyz != xyz && p.lines.contains(&(n.origin.src.file, n.origin.src.line)) {
                let k =
                    ErrorKind::Invalid(format!("node {id} is written with a *PARAMETER value (`<name>`); its coordinates are not edited"));
                return Err(DeckError::at(self.deck.location(n.origin.src.file, n.origin.src.line), k));
            }
        }
        let mut flat = self.flat.clone();
        edit::set_coordinates_rounded(&mut p.deck, &self.model, &mut flat, coords, digits)?;
        edit::set_coordinates_rounded(&mut self.deck, &self.model, &mut self.flat, coords, digits)
    }

    /// Every warning: lexical (long lines under ccx …), unknown element types, flattening.
    pub fn warnings(&self) -> Vec<Warning> {
        let mut w = self.deck.warnings.clone();
        w.extend(self.model.warnings.iter().cloned());
        for (t, n) in &self.model.unknown_element_types {
            w.push(Warning { location: None, message: format!("unknown element type {t} ({n} elements) kept opaque") });
        }
        w.extend(self.flat.warnings.iter().cloned());
        w
    }

    /// Global node ids in flat order; the position is the dense index the solvers use.
    pub fn node_ids(&self) -> Vec<i64> {
        self.flat.nodes.iter().map(|n| n.id).collect()
    }

    /// Current global coordinates, dense order.
    pub fn coords(&self) -> Vec<[f64; 3]> {
        self.flat.nodes.iter().map(|n| n.xyz).collect()
    }

    /// Set global coordinates `(global node id, xyz)`; only those node lines change. Nothing
    /// changes on error. Returns the number of deck lines changed.
    pub fn set_coordinates(&mut self, coords: &[(i64, [f64; 3])]) -> Result<usize, DeckError> {
        self.edit(coords, None)
    }

    /// [`Self::set_dense_coordinates`] with every written value rounded to `digits`
    /// significant digits in the frame it is written in (see [`edit::set_coordinates_rounded`]).
    pub fn set_dense_coordinates_rounded(&mut self, coords: &[[f64; 3]], digits: usize) -> Result<usize, DeckError> {
        let pairs = self.dense_pairs(coords)?;
        self.edit(&pairs, Some(digits))
    }

    /// (global id, coordinates) for coordinates given by dense index.
    fn dense_pairs(&self, coords: &[[f64; 3]]) -> Result<Vec<(i64, [f64; 3])>, DeckError> {
        if coords.len() != self.flat.nodes.len() {
            return Err(DeckError::bare(ErrorKind::Invalid(format!(
                "{} coordinates given for {} nodes",
                coords.len(),
                self.flat.nodes.len()
            ))));
        }
        Ok(self.flat.nodes.iter().zip(coords).map(|(n, &c)| (n.id, c)).collect())
    }

    /// Set coordinates by dense index (as in `FeModel::coords`).
    pub fn set_dense_coordinates(&mut self, coords: &[[f64; 3]]) -> Result<usize, DeckError> {
        let pairs = self.dense_pairs(coords)?;
        self.set_coordinates(&pairs)
    }

    /// Every file's bytes (root first) as `(path as named, bytes)`; unchanged files are
    /// byte-identical to the input. The caller writes them (atomically).
    pub fn write_files(&self) -> Vec<(PathBuf, Vec<u8>)> {
        self.deck.write_files()
    }

    /// [`Deck::files_for_output`] of the deck as edited.
    pub fn files_for_output(&self, root_out: &Path) -> (Vec<(PathBuf, Vec<u8>)>, Vec<PathBuf>) {
        self.deck.files_for_output(root_out)
    }

    /// Whether the deck uses `*Part`/`*Instance`.
    pub fn has_parts(&self) -> bool {
        !self.model.parts.is_empty() || !self.model.instances.is_empty()
    }

    /// The flat model-definition deck (no `*STEP`, includes inlined, parts flattened) with
    /// the current coordinates, and what could not be carried over (ties of part decks …).
    pub fn flat_model_deck(&self) -> (String, Vec<String>) {
        self.flat_model_deck_leaving_out(&[])
    }

    /// [`Self::flat_model_deck`] without the blocks of the `leave_out` keywords (squeezed
    /// upper-case names, e.g. `CONTACTPAIR`).
    pub fn flat_model_deck_leaving_out(&self, leave_out: &[&str]) -> (String, Vec<String>) {
        if self.has_parts() {
            flatdeck::generate_flat(self.deck_as_read(), &self.flat, leave_out)
        } else {
            (flatdeck::inline_without_steps(self.deck_as_read(), leave_out), Vec::new())
        }
    }

    /// The whole deck written flat: the flat model definition followed by the original
    /// steps (includes inlined). This is how a deck whose part is used by several instances
    /// is written after a morph (its part-local coordinates cannot be edited per instance);
    /// apply the new coordinates with [`Self::set_flat_coordinates`] first.
    pub fn flattened_deck(&self) -> (String, Vec<String>) {
        let (mut text, mut omitted) = self.flat_model_deck();
        let (steps, unresolved) = self.steps_text();
        text.push_str(&steps);
        omitted.extend(unresolved);
        (text, omitted)
    }

    /// The steps as written (includes inlined), for a deck with parts on the flat model's
    /// ids, with the labels that could not be put on them ([`flatdeck::flat_steps_text`]).
    pub fn steps_text(&self) -> (String, Vec<String>) {
        if self.has_parts() {
            flatdeck::flat_steps_text(self.deck_as_read(), &self.flat)
        } else {
            (flatdeck::steps_text(self.deck_as_read()), Vec::new())
        }
    }

    /// Set global coordinates in the flat view only (deck lines untouched), for decks that
    /// are then written with [`Self::flattened_deck`] / [`Self::flat_model_deck`].
    pub fn set_flat_coordinates(&mut self, coords: &[(i64, [f64; 3])]) -> Result<(), DeckError> {
        if !self.has_parts() {
            return self.set_coordinates(coords).map(|_| ());
        }
        for &(id, xyz) in coords {
            if !self.flat.node_index.contains_key(&id) {
                return Err(DeckError::bare(ErrorKind::UnknownNode(id)));
            }
            if let Some(v) = xyz.iter().find(|v| !v.is_finite()) {
                return Err(DeckError::bare(ErrorKind::NonFinite { id, value: *v }));
            }
        }
        for &(id, xyz) in coords {
            let i = self.flat.node_index[&id];
            self.flat.nodes[i].xyz = xyz;
        }
        Ok(())
    }

    /// Like [`Self::flat_model_deck_leaving_out`] with other coordinates, without changing `self`.
    pub fn flat_model_deck_with(&self, coords: &[(i64, [f64; 3])], leave_out: &[&str]) -> Result<(String, Vec<String>), DeckError> {
        let mut copy = self.clone();
        copy.set_flat_coordinates(coords)?;
        Ok(copy.flat_model_deck_leaving_out(leave_out))
    }
}
