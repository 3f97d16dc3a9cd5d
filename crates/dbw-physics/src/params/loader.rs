//! ROS 2 parameter files (`node_name: ros__parameters: ...`) turned into typed, validated
//! structs.
//!
//! The layout is the one `ros2 run ... --ros-args --params-file FILE` reads: the top level
//! maps node names (`node`, `/node`, `/ns/node`, or the wildcards `/**` and `/**/node`) to a
//! `ros__parameters` mapping. Nested mappings are ROS's dotted parameter names
//! (`mrd: {coil_time_constant_s: 0.01}` is the parameter `mrd.coil_time_constant_s`).
//! Several files are merged in order (later wins), then `-p name:=value` overrides, then the
//! whole set is deserialised into the node's struct (`deny_unknown_fields`: unknown and missing
//! keys are errors) and range-checked. Every error names the file (or the command line), the
//! key and what was expected.

// The errors carry the file, the key, the value and what was expected, for the message;
// they are made once, at start-up, so their size costs nothing that matters.
#![allow(clippy::result_large_err)]

use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};

use serde::de::DeserializeOwned;
use serde_norway::{Mapping, Value};

/// Where a parameter value came from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Origin {
    /// A parameter file on disk.
    File(PathBuf),
    /// A `-p name:=value` override.
    CommandLine,
    /// YAML text given in memory (tests, embedded defaults), with a name for messages.
    Text(String),
    /// A value set at run time (for example over the ROS parameter services).
    Runtime,
}

impl fmt::Display for Origin {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Origin::File(p) => write!(f, "{}", p.display()),
            Origin::CommandLine => write!(f, "command line"),
            Origin::Text(name) => write!(f, "{name}"),
            Origin::Runtime => write!(f, "runtime parameter set"),
        }
    }
}

/// Why a parameter set could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum ParamError {
    /// The file could not be read.
    #[error("{file}: cannot read the parameter file")]
    Read {
        /// The file.
        file: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// The text is not YAML.
    #[error("{origin}: not valid YAML: {message}")]
    Yaml {
        /// Where the text came from.
        origin: Origin,
        /// The parser's message (with line and column).
        message: String,
    },
    /// The YAML is not in the ROS 2 parameter-file layout.
    #[error("{origin}: {message}")]
    Layout {
        /// Where the text came from.
        origin: Origin,
        /// What is wrong with the layout.
        message: String,
    },
    /// A key that the node does not have.
    #[error("{origin}: unknown parameter `{key}` for node `{node}`; expected {expected}")]
    UnknownKey {
        /// Where the key was set.
        origin: Origin,
        /// The node whose parameters were loaded.
        node: String,
        /// The dotted key.
        key: String,
        /// The keys allowed at that level.
        expected: String,
    },
    /// A key that the node needs and no file set.
    #[error("missing parameter `{key}` for node `{node}` (searched: {searched})")]
    MissingKey {
        /// The node whose parameters were loaded.
        node: String,
        /// The dotted key.
        key: String,
        /// The sources that were read.
        searched: String,
    },
    /// A value of the wrong type (a string where a number is expected, ...).
    #[error("{origin}: parameter `{key}` of node `{node}`: {message}")]
    WrongType {
        /// Where the value was set.
        origin: Origin,
        /// The node whose parameters were loaded.
        node: String,
        /// The dotted key.
        key: String,
        /// What was found and what was expected.
        message: String,
    },
    /// A value outside its allowed range.
    #[error("{origin}: parameter `{key}` of node `{node}` is {value}; expected {expected}")]
    OutOfRange {
        /// Where the value was set.
        origin: Origin,
        /// The node whose parameters were loaded.
        node: String,
        /// The dotted key.
        key: String,
        /// The value found.
        value: String,
        /// The allowed range.
        expected: String,
    },
    /// A `-p name:=value` that does not parse.
    #[error("bad parameter override `{text}`: {message}")]
    BadOverride {
        /// The override as given.
        text: String,
        /// What is wrong with it.
        message: String,
    },
}

/// One flattened parameter and where it was set.
#[derive(Debug, Clone, PartialEq)]
pub struct ParamEntry {
    /// The value (a scalar or a sequence).
    pub value: Value,
    /// Where the value was set last.
    pub origin: Origin,
}

/// The parameters of one node, gathered from files and overrides, not yet typed.
#[derive(Debug, Clone)]
pub struct ParamSet {
    node: String,
    namespace: String,
    entries: BTreeMap<String, ParamEntry>,
    searched: Vec<Origin>,
}

impl ParamSet {
    /// An empty set for the node `node` in the root namespace.
    pub fn new(node: &str) -> Self {
        Self::with_namespace(node, "/")
    }

    /// An empty set for the node `node` in `namespace` (`/` or `/ns`).
    pub fn with_namespace(node: &str, namespace: &str) -> Self {
        ParamSet {
            node: node.to_string(),
            namespace: namespace.to_string(),
            entries: BTreeMap::new(),
            searched: Vec::new(),
        }
    }

    /// Loads the parameters of `node` from `files` in order (later files win).
    pub fn from_files<P: AsRef<Path>>(node: &str, files: &[P]) -> Result<Self, ParamError> {
        let mut set = ParamSet::new(node);
        for file in files {
            set.add_file(file.as_ref())?;
        }
        Ok(set)
    }

    /// The node these parameters are for.
    pub fn node(&self) -> &str {
        &self.node
    }

    /// Reads one parameter file and merges the sections that apply to this node.
    pub fn add_file(&mut self, path: &Path) -> Result<(), ParamError> {
        let text = std::fs::read_to_string(path).map_err(|source| ParamError::Read {
            file: path.to_path_buf(),
            source,
        })?;
        self.add_text(&text, Origin::File(path.to_path_buf()))
    }

    /// Merges YAML text in the parameter-file layout.
    pub fn add_text(&mut self, text: &str, origin: Origin) -> Result<(), ParamError> {
        self.searched.push(origin.clone());
        let doc: Value = serde_norway::from_str(text).map_err(|e| ParamError::Yaml {
            origin: origin.clone(),
            message: e.to_string(),
        })?;
        let top = match doc {
            Value::Mapping(m) => m,
            Value::Null => return Ok(()),
            _ => {
                return Err(ParamError::Layout {
                    origin,
                    message: "expected a mapping of node names to `ros__parameters`".into(),
                });
            }
        };
        // Wildcard sections apply first, so that a node's own section overrides them
        // whatever their order in the file.
        let mut wildcard = Vec::new();
        let mut specific = Vec::new();
        for (name, section) in top {
            let Value::String(name) = name else {
                return Err(ParamError::Layout {
                    origin,
                    message: format!("node names must be strings, found {name:?}"),
                });
            };
            match self.match_node_name(&name) {
                Some(true) => wildcard.push((name, section)),
                Some(false) => specific.push((name, section)),
                None => {}
            }
        }
        for (name, section) in wildcard.into_iter().chain(specific) {
            let params = ros_parameters(&name, section, &origin)?;
            let mut flat = Vec::new();
            flatten("", params, &mut flat);
            for (key, value) in flat {
                self.entries.insert(
                    key,
                    ParamEntry {
                        value,
                        origin: origin.clone(),
                    },
                );
            }
        }
        Ok(())
    }

    /// `Some(true)` for a wildcard that applies, `Some(false)` for this node's own name,
    /// `None` for another node.
    fn match_node_name(&self, name: &str) -> Option<bool> {
        let full = if self.namespace == "/" {
            format!("/{}", self.node)
        } else {
            format!("{}/{}", self.namespace, self.node)
        };
        if name == "/**" || name == "**" || name == format!("/**/{}", self.node) {
            Some(true)
        } else if name == self.node || name == full {
            Some(false)
        } else {
            None
        }
    }

    /// Sets one dotted key to a value.
    pub fn set(&mut self, key: &str, value: Value, origin: Origin) {
        self.entries
            .insert(key.to_string(), ParamEntry { value, origin });
    }

    /// Applies `name:=value` as `-p` does: the value is read as YAML (so `1`, `1.5`,
    /// `true`, `mrd` and `[1, 2]` get their natural types).
    pub fn apply_override(&mut self, text: &str) -> Result<(), ParamError> {
        let (key, raw) = text
            .split_once(":=")
            .ok_or_else(|| ParamError::BadOverride {
                text: text.to_string(),
                message: "expected name:=value".into(),
            })?;
        if key.is_empty() || key.contains(char::is_whitespace) {
            return Err(ParamError::BadOverride {
                text: text.to_string(),
                message: "the name must be a non-empty dotted parameter name".into(),
            });
        }
        let value: Value = serde_norway::from_str(raw).map_err(|e| ParamError::BadOverride {
            text: text.to_string(),
            message: e.to_string(),
        })?;
        self.searched.push(Origin::CommandLine);
        self.set(key, value, Origin::CommandLine);
        Ok(())
    }

    /// A copy without the given keys (to split shared parameters from a node's own).
    pub fn without_keys(&self, keys: &[&str]) -> ParamSet {
        let mut copy = self.clone();
        copy.entries.retain(|k, _| !keys.contains(&k.as_str()));
        copy
    }

    /// A copy holding only the given keys, with the same record of the sources read.
    pub fn only_keys(&self, keys: &[&str]) -> ParamSet {
        let mut copy = self.clone();
        copy.entries.retain(|k, _| keys.contains(&k.as_str()));
        copy
    }

    /// A copy without the keys that start with `prefix`.
    pub fn without_prefix(&self, prefix: &str) -> ParamSet {
        let mut copy = self.clone();
        copy.entries.retain(|k, _| !k.starts_with(prefix));
        copy
    }

    /// A copy holding only the keys that start with `prefix`, with the prefix removed.
    pub fn only_prefix(&self, prefix: &str) -> ParamSet {
        let mut copy = self.clone();
        copy.entries = self
            .entries
            .iter()
            .filter_map(|(k, e)| {
                k.strip_prefix(prefix)
                    .map(|rest| (rest.to_string(), e.clone()))
            })
            .collect();
        copy
    }

    /// The flattened entries, sorted by key.
    pub fn entries(&self) -> &BTreeMap<String, ParamEntry> {
        &self.entries
    }

    /// The value of one dotted key, if set.
    pub fn get(&self, key: &str) -> Option<&Value> {
        self.entries.get(key).map(|e| &e.value)
    }

    /// Builds the node's typed parameters and checks their ranges.
    pub fn extract<T: DeserializeOwned + Validate>(&self) -> Result<T, ParamError> {
        let nested = self.nested();
        let typed: T = serde_path_to_error::deserialize(nested).map_err(|e| {
            let path = e.path().to_string();
            let message = e.into_inner().to_string();
            self.classify_serde_error(&path, &message)
        })?;
        let mut check = Check::default();
        typed.validate(&mut check);
        if let Some(problem) = check.problems.into_iter().next() {
            return Err(ParamError::OutOfRange {
                origin: self.origin_of(&problem.key),
                node: self.node.clone(),
                key: problem.key,
                value: problem.value,
                expected: problem.expected,
            });
        }
        Ok(typed)
    }

    fn nested(&self) -> Value {
        let mut root = Mapping::new();
        for (key, entry) in &self.entries {
            insert_dotted(&mut root, key, entry.value.clone());
        }
        Value::Mapping(root)
    }

    fn origin_of(&self, key: &str) -> Origin {
        if let Some(e) = self.entries.get(key) {
            return e.origin.clone();
        }
        // A key under a section that was set as a whole: report the first entry below it.
        let prefix = format!("{key}.");
        self.entries
            .iter()
            .find(|(k, _)| k.starts_with(&prefix))
            .map(|(_, e)| e.origin.clone())
            .unwrap_or_else(|| {
                self.searched
                    .last()
                    .cloned()
                    .unwrap_or(Origin::Text("(no parameters)".into()))
            })
    }

    fn searched_list(&self) -> String {
        if self.searched.is_empty() {
            "no files".into()
        } else {
            self.searched
                .iter()
                .map(|o| o.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        }
    }

    fn classify_serde_error(&self, path: &str, message: &str) -> ParamError {
        // serde_path_to_error's path ends with the offending field for an unknown key
        // (it failed while reading that key) but not for a missing one.
        let join = |field: &str| {
            if path.is_empty() || path == "." {
                field.to_string()
            } else if path == field || path.ends_with(&format!(".{field}")) {
                path.to_string()
            } else {
                format!("{path}.{field}")
            }
        };
        if let Some(rest) = message.strip_prefix("unknown field ") {
            let field = backticked(rest).unwrap_or_default();
            let expected = rest
                .split_once("expected ")
                .map(|(_, e)| e.replace('`', ""))
                .unwrap_or_else(|| "no fields".into());
            let key = join(&field);
            return ParamError::UnknownKey {
                origin: self.origin_of(&key),
                node: self.node.clone(),
                key,
                expected,
            };
        }
        if let Some(rest) = message.strip_prefix("missing field ") {
            let field = backticked(rest).unwrap_or_default();
            return ParamError::MissingKey {
                node: self.node.clone(),
                key: join(&field),
                searched: self.searched_list(),
            };
        }
        let key = if path == "." {
            String::new()
        } else {
            path.to_string()
        };
        ParamError::WrongType {
            origin: self.origin_of(&key),
            node: self.node.clone(),
            key,
            message: message.to_string(),
        }
    }
}

fn backticked(text: &str) -> Option<String> {
    let start = text.find('`')? + 1;
    let len = text[start..].find('`')?;
    Some(text[start..start + len].to_string())
}

fn ros_parameters(name: &str, section: Value, origin: &Origin) -> Result<Mapping, ParamError> {
    let layout_error = |message: String| ParamError::Layout {
        origin: origin.clone(),
        message,
    };
    let Value::Mapping(mut section) = section else {
        return Err(layout_error(format!(
            "`{name}` must map to a mapping with the key `ros__parameters`"
        )));
    };
    let params = section
        .remove("ros__parameters")
        .ok_or_else(|| layout_error(format!("`{name}` has no `ros__parameters` key")))?;
    if let Some((other, _)) = section.into_iter().next() {
        return Err(layout_error(format!(
            "`{name}` may only hold `ros__parameters`, found {other:?}"
        )));
    }
    match params {
        Value::Mapping(m) => Ok(m),
        Value::Null => Ok(Mapping::new()),
        _ => Err(layout_error(format!(
            "`{name}.ros__parameters` must be a mapping of parameter names to values"
        ))),
    }
}

fn flatten(prefix: &str, map: Mapping, out: &mut Vec<(String, Value)>) {
    for (k, v) in map {
        let k = match k {
            Value::String(s) => s,
            other => serde_norway::to_string(&other)
                .unwrap_or_default()
                .trim()
                .to_string(),
        };
        let key = if prefix.is_empty() {
            k
        } else {
            format!("{prefix}.{k}")
        };
        match v {
            Value::Mapping(inner) => flatten(&key, inner, out),
            leaf => out.push((key, leaf)),
        }
    }
}

fn insert_dotted(root: &mut Mapping, key: &str, value: Value) {
    match key.split_once('.') {
        None => {
            root.insert(Value::String(key.to_string()), value);
        }
        Some((head, rest)) => {
            let slot = root
                .entry(Value::String(head.to_string()))
                .or_insert_with(|| Value::Mapping(Mapping::new()));
            if !matches!(slot, Value::Mapping(_)) {
                *slot = Value::Mapping(Mapping::new());
            }
            if let Value::Mapping(inner) = slot {
                insert_dotted(inner, rest, value);
            }
        }
    }
}

/// Range checks of a typed parameter struct.
pub trait Validate {
    /// Records every value outside its range in `check`, under its dotted key.
    fn validate(&self, check: &mut Check);
}

/// One value outside its range.
#[derive(Debug, Clone, PartialEq)]
pub struct Problem {
    /// The dotted key.
    pub key: String,
    /// The value found, printed.
    pub value: String,
    /// What was expected.
    pub expected: String,
}

/// Collects range problems under dotted keys.
#[derive(Debug, Default)]
pub struct Check {
    prefix: String,
    problems: Vec<Problem>,
}

impl Check {
    fn key(&self, key: &str) -> String {
        if self.prefix.is_empty() {
            key.to_string()
        } else {
            format!("{}.{key}", self.prefix)
        }
    }

    /// Records a problem when `ok` is false.
    pub fn that(&mut self, key: &str, ok: bool, value: impl fmt::Display, expected: &str) {
        if !ok {
            let key = self.key(key);
            self.problems.push(Problem {
                key,
                value: value.to_string(),
                expected: expected.to_string(),
            });
        }
    }

    /// `value` must be finite and > 0.
    pub fn positive(&mut self, key: &str, value: f64) {
        self.that(
            key,
            value.is_finite() && value > 0.0,
            value,
            "a finite number > 0",
        );
    }

    /// `value` must be finite and >= 0.
    pub fn non_negative(&mut self, key: &str, value: f64) {
        self.that(
            key,
            value.is_finite() && value >= 0.0,
            value,
            "a finite number >= 0",
        );
    }

    /// `value` must be finite (any sign).
    pub fn finite(&mut self, key: &str, value: f64) {
        self.that(key, value.is_finite(), value, "a finite number");
    }

    /// `lo <= value <= hi`.
    pub fn within(&mut self, key: &str, value: f64, lo: f64, hi: f64) {
        self.that(
            key,
            value.is_finite() && value >= lo && value <= hi,
            value,
            &format!("a number in [{lo}, {hi}]"),
        );
    }

    /// `lo < value < hi`.
    pub fn strictly_within(&mut self, key: &str, value: f64, lo: f64, hi: f64) {
        self.that(
            key,
            value.is_finite() && value > lo && value < hi,
            value,
            &format!("a number in ({lo}, {hi})"),
        );
    }

    /// `value >= lo`.
    pub fn at_least(&mut self, key: &str, value: f64, lo: f64) {
        self.that(
            key,
            value.is_finite() && value >= lo,
            value,
            &format!("a finite number >= {lo}"),
        );
    }

    /// Integer `lo <= value <= hi`.
    pub fn count_within(&mut self, key: &str, value: u64, lo: u64, hi: u64) {
        self.that(
            key,
            (lo..=hi).contains(&value),
            value,
            &format!("an integer in [{lo}, {hi}]"),
        );
    }

    /// Checks a nested section under `key`.
    pub fn nested(&mut self, key: &str, f: impl FnOnce(&mut Check)) {
        let mut inner = Check {
            prefix: self.key(key),
            problems: Vec::new(),
        };
        f(&mut inner);
        self.problems.append(&mut inner.problems);
    }

    /// The problems recorded so far.
    pub fn problems(&self) -> &[Problem] {
        &self.problems
    }
}

/// Checks that every section of the parameter file `path` names one of `nodes` (bare,
/// `/name`, `/**/name`) or is the wildcard `/**`. A node ignores the sections of other
/// nodes, as ROS does; a runner that loads every node of the graph can use this to catch
/// a section whose name is misspelled, which would otherwise be ignored without a word.
pub fn check_section_names(path: &Path, nodes: &[&str]) -> Result<(), ParamError> {
    let text = std::fs::read_to_string(path).map_err(|source| ParamError::Read {
        file: path.to_path_buf(),
        source,
    })?;
    let origin = Origin::File(path.to_path_buf());
    let doc: Value = serde_norway::from_str(&text).map_err(|e| ParamError::Yaml {
        origin: origin.clone(),
        message: e.to_string(),
    })?;
    let Value::Mapping(top) = doc else {
        return Ok(());
    };
    for name in top.keys() {
        let Value::String(name) = name else {
            continue;
        };
        let bare = name
            .strip_prefix("/**/")
            .or_else(|| name.strip_prefix('/'))
            .unwrap_or(name);
        if name == "/**" || name == "**" || nodes.contains(&bare) {
            continue;
        }
        return Err(ParamError::Layout {
            origin,
            message: format!(
                "section `{name}` names no node of the graph; expected `/**` or one of {}",
                nodes
                    .iter()
                    .map(|n| format!("`{n}`"))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        });
    }
    Ok(())
}
