//! The fitted parameters as a ROS 2 parameter file for the damper node (`damper:` /
//! `ros__parameters:`), holding only the keys the fit changes, each with a comment; read
//! after the project's own files by `damp-by-wire simulate --params FILE` and by the nodes.

use std::path::Path;

use dbw_physics::params::{DamperParams, ParamSet, node};
use dbw_physics::runner::extract_own;

use crate::error::{IdentError, Result};
use crate::model::FileKey;

enum Tree {
    Leaf(f64, String),
    Branch(Vec<(String, Tree)>),
}

fn insert(children: &mut Vec<(String, Tree)>, path: &[&str], value: f64, comment: &str) {
    let Some((head, rest)) = path.split_first() else {
        return;
    };
    if rest.is_empty() {
        children.push((head.to_string(), Tree::Leaf(value, comment.to_string())));
        return;
    }
    if let Some((_, Tree::Branch(inner))) = children.iter_mut().find(|(k, _)| k == head) {
        insert(inner, rest, value, comment);
        return;
    }
    let mut inner = Vec::new();
    insert(&mut inner, rest, value, comment);
    children.push((head.to_string(), Tree::Branch(inner)));
}

/// A float as YAML reads it back exactly: Rust's shortest round-trip form, with a `.0`
/// added where it would otherwise read as an integer.
fn yaml_float(v: f64) -> String {
    let s = format!("{v:?}");
    if s.contains(['.', 'e', 'E']) || !v.is_finite() {
        s
    } else {
        format!("{s}.0")
    }
}

fn render(children: &[(String, Tree)], indent: usize, out: &mut String) {
    let pad = " ".repeat(indent);
    for (key, tree) in children {
        match tree {
            Tree::Leaf(value, comment) => {
                for line in comment.lines() {
                    out.push_str(&format!("{pad}# {line}\n"));
                }
                // A switch (an effect without parameters) is written as `enabled: true`.
                let text = if key == "enabled" {
                    "true".to_string()
                } else {
                    yaml_float(*value)
                };
                out.push_str(&format!("{pad}{key}: {text}\n"));
            }
            Tree::Branch(inner) => {
                out.push_str(&format!("{pad}{key}:\n"));
                render(inner, indent + 2, out);
            }
        }
    }
}

/// The text of a parameter file with `header` comment lines and `keys` under
/// `damper.ros__parameters`.
pub fn render_file(header: &[String], keys: &[FileKey]) -> String {
    let mut out = String::new();
    for line in header {
        out.push_str(&format!("# {line}\n"));
    }
    let mut tree = Vec::new();
    for k in keys {
        let path: Vec<&str> = k.key.split('.').collect();
        insert(&mut tree, &path, k.value, &k.comment);
    }
    out.push_str(&format!("{}:\n  ros__parameters:\n", node::DAMPER));
    render(&tree, 4, &mut out);
    out
}

/// Writes the file and checks that it loads, after `base_files`, as the damper node's
/// parameters with every range check passing.
pub fn write_and_verify(
    path: &Path,
    header: &[String],
    keys: &[FileKey],
    base_files: &[std::path::PathBuf],
) -> Result<DamperParams> {
    let text = render_file(header, keys);
    std::fs::write(path, text).map_err(|source| IdentError::Io {
        file: path.to_path_buf(),
        source,
    })?;
    verify(path, base_files)
}

/// Loads `base_files` then `path` for the damper node and extracts its typed parameters.
pub fn verify(path: &Path, base_files: &[std::path::PathBuf]) -> Result<DamperParams> {
    let mut files = base_files.to_vec();
    files.push(path.to_path_buf());
    let err = |e: dbw_physics::params::ParamError| IdentError::ParamFile {
        file: path.to_path_buf(),
        message: e.to_string(),
    };
    let set = ParamSet::from_files(node::DAMPER, &files).map_err(err)?;
    extract_own::<DamperParams>(&set).map_err(err)
}
