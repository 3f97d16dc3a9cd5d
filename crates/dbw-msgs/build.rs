//! Generates the Rust types of `msgs/msg/*.msg` (the ROS 2 interface package
//! `suspension_msgs`), so that a field added to a .msg file is a field of the Rust type on
//! the next build, and the two cannot drift.
//!
//! Supported: the primitive types the package uses, `string`, nested `pkg/Type` and
//! unbounded arrays `T[]`; constants `TYPE NAME = VALUE`. Anything else stops the build
//! with the file and line.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

fn main() {
    let manifest = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").expect("cargo sets it"));
    let msg_dir = manifest.join("../../msgs/msg");
    println!("cargo:rerun-if-changed={}", msg_dir.display());
    let mut files: Vec<PathBuf> = std::fs::read_dir(&msg_dir)
        .unwrap_or_else(|e| panic!("{}: {e}", msg_dir.display()))
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "msg"))
        .collect();
    files.sort();
    let mut out = String::new();
    for file in &files {
        println!("cargo:rerun-if-changed={}", file.display());
        out.push_str(&generate(file));
    }
    let dest = PathBuf::from(std::env::var("OUT_DIR").expect("cargo sets it")).join("generated.rs");
    std::fs::write(&dest, out).unwrap_or_else(|e| panic!("{}: {e}", dest.display()));
}

struct Field {
    doc: Vec<String>,
    rust_type: String,
    name: String,
}

struct Constant {
    doc: Vec<String>,
    rust_type: String,
    name: String,
    value: String,
}

fn primitive(ty: &str) -> Option<&'static str> {
    Some(match ty {
        "bool" => "bool",
        "byte" | "uint8" | "char" => "u8",
        "int8" => "i8",
        "int16" => "i16",
        "uint16" => "u16",
        "int32" => "i32",
        "uint32" => "u32",
        "int64" => "i64",
        "uint64" => "u64",
        "float32" => "f32",
        "float64" => "f64",
        "string" => "String",
        _ => return None,
    })
}

fn rust_type(ty: &str, file: &Path, line: usize) -> String {
    if let Some(inner) = ty.strip_suffix("[]") {
        return format!("Vec<{}>", rust_type(inner, file, line));
    }
    if let Some(p) = primitive(ty) {
        return p.to_string();
    }
    match ty {
        "std_msgs/Header" | "Header" => "crate::Header".into(),
        "builtin_interfaces/Time" => "crate::Time".into(),
        _ => panic!(
            "{}:{line}: type `{ty}` is not supported by the generator",
            file.display()
        ),
    }
}

fn generate(file: &Path) -> String {
    let text = std::fs::read_to_string(file).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
    let name = file
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or_else(|| panic!("{}: bad file name", file.display()))
        .to_string();
    let mut fields = Vec::new();
    let mut constants = Vec::new();
    let mut doc: Vec<String> = Vec::new();
    let mut header_doc: Vec<String> = Vec::new();
    let mut seen_field = false;
    for (i, raw) in text.lines().enumerate() {
        let line_no = i + 1;
        let trimmed = raw.trim();
        if trimmed.is_empty() {
            if !seen_field && fields.is_empty() && constants.is_empty() && header_doc.is_empty() {
                header_doc = std::mem::take(&mut doc);
            }
            continue;
        }
        if let Some(comment) = trimmed.strip_prefix('#') {
            doc.push(comment.trim().to_string());
            continue;
        }
        let code = trimmed.split('#').next().unwrap_or("").trim();
        let (ty, rest) = code
            .split_once(char::is_whitespace)
            .unwrap_or_else(|| panic!("{}:{line_no}: expected `type name`", file.display()));
        let rest = rest.trim();
        if let Some((cname, value)) = rest.split_once('=') {
            constants.push(Constant {
                doc: std::mem::take(&mut doc),
                rust_type: rust_type(ty, file, line_no),
                name: cname.trim().to_string(),
                value: value.trim().to_string(),
            });
        } else {
            if rest.contains(char::is_whitespace) {
                panic!(
                    "{}:{line_no}: default values are not supported",
                    file.display()
                );
            }
            seen_field = true;
            fields.push(Field {
                doc: std::mem::take(&mut doc),
                rust_type: rust_type(ty, file, line_no),
                name: rest.to_string(),
            });
        }
    }
    let mut s = String::new();
    let type_doc = if header_doc.is_empty() {
        vec![format!("`suspension_msgs/msg/{name}`.")]
    } else {
        header_doc
    };
    for d in &type_doc {
        let _ = writeln!(s, "/// {d}");
    }
    let _ = writeln!(s, "///\n/// Generated from `msgs/msg/{name}.msg`.");
    let _ = writeln!(
        s,
        "#[derive(Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize)]"
    );
    let _ = writeln!(s, "pub struct {name} {{");
    for f in &fields {
        for d in &f.doc {
            let _ = writeln!(s, "    /// {d}");
        }
        if f.doc.is_empty() {
            let _ = writeln!(s, "    /// `{}`.", f.name);
        }
        let _ = writeln!(s, "    pub {}: {},", f.name, f.rust_type);
    }
    let _ = writeln!(s, "}}\n");
    let _ = writeln!(s, "impl {name} {{");
    for c in &constants {
        for d in &c.doc {
            let _ = writeln!(s, "    /// {d}");
        }
        if c.doc.is_empty() {
            let _ = writeln!(s, "    /// `{}`.", c.name);
        }
        let _ = writeln!(
            s,
            "    pub const {}: {} = {};",
            c.name, c.rust_type, c.value
        );
    }
    let _ = writeln!(s, "}}\n");
    let field_names: Vec<String> = fields.iter().map(|f| format!("{:?}", f.name)).collect();
    let _ = writeln!(
        s,
        "impl crate::RosMessage for {name} {{\n    const PACKAGE: &'static str = \"suspension_msgs\";\n    const NAME: &'static str = {name:?};\n    const DEFINITION: &'static str = {text:?};\n    const FIELDS: &'static [&'static str] = &[{}];\n}}\n",
        field_names.join(", ")
    );
    s
}
