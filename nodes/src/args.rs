//! The ROS 2 command line: `NODE [args] --ros-args [-p name:=value] [--params-file FILE]
//! [-r from:=to] [-r __ns:=/ns] [-r __node:=name] [--log-level LEVEL] [--]`.
//!
//! ros2-client does not parse these; this module does, as rcl would.

use std::path::PathBuf;

/// Why the command line was refused.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ArgsError {
    /// A flag that needs a value came last.
    #[error("`{0}` needs a value")]
    MissingValue(String),
    /// A remap or parameter without `:=`.
    #[error("`{flag} {value}`: expected NAME:=VALUE")]
    NotAnAssignment {
        /// The flag.
        flag: String,
        /// Its value.
        value: String,
    },
    /// A ROS argument this node does not support.
    #[error("unsupported ROS argument `{0}`")]
    Unsupported(String),
    /// An argument outside `--ros-args`.
    #[error("unexpected argument `{0}` (node options go after --ros-args)")]
    Unexpected(String),
    /// A namespace or node name that ROS would refuse.
    #[error("bad {what} `{value}`: {why}")]
    BadName {
        /// Namespace or node name.
        what: &'static str,
        /// The value.
        value: String,
        /// Why.
        why: &'static str,
    },
}

/// The ROS arguments of one node process.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RosArgs {
    /// `--params-file` files, in order.
    pub params_files: Vec<PathBuf>,
    /// `-p name:=value` overrides, in order.
    pub overrides: Vec<String>,
    /// `-r from:=to` name remaps (not `__ns` or `__node`).
    pub remaps: Vec<(String, String)>,
    /// `-r __ns:=/ns`.
    pub namespace: Option<String>,
    /// `-r __node:=name`.
    pub node_name: Option<String>,
    /// `--log-level LEVEL` (accepted; the nodes log at info and above to rosout).
    pub log_level: Option<String>,
}

impl RosArgs {
    /// Parses the arguments after the program name. Everything must be inside a
    /// `--ros-args` section (the nodes have no options of their own).
    pub fn parse<I: IntoIterator<Item = String>>(args: I) -> Result<RosArgs, ArgsError> {
        let mut out = RosArgs::default();
        let mut in_ros = false;
        let mut it = args.into_iter();
        while let Some(arg) = it.next() {
            if arg == "--ros-args" {
                in_ros = true;
                continue;
            }
            if arg == "--" {
                in_ros = false;
                continue;
            }
            if !in_ros {
                return Err(ArgsError::Unexpected(arg));
            }
            let mut value = |flag: &str| {
                it.next()
                    .ok_or_else(|| ArgsError::MissingValue(flag.to_string()))
            };
            match arg.as_str() {
                "-p" | "--param" => {
                    let v = value(&arg)?;
                    if !v.contains(":=") {
                        return Err(ArgsError::NotAnAssignment {
                            flag: arg,
                            value: v,
                        });
                    }
                    out.overrides.push(v);
                }
                "--params-file" => out.params_files.push(PathBuf::from(value(&arg)?)),
                "-r" | "--remap" => {
                    let v = value(&arg)?;
                    let Some((from, to)) = v.split_once(":=") else {
                        return Err(ArgsError::NotAnAssignment {
                            flag: arg,
                            value: v,
                        });
                    };
                    match from {
                        "__ns" => out.namespace = Some(check_namespace(to)?),
                        "__node" | "__name" => out.node_name = Some(check_node_name(to)?),
                        _ => out.remaps.push((from.to_string(), to.to_string())),
                    }
                }
                "--log-level" => out.log_level = Some(value(&arg)?),
                other => return Err(ArgsError::Unsupported(other.to_string())),
            }
        }
        Ok(out)
    }
}

fn check_namespace(ns: &str) -> Result<String, ArgsError> {
    let bad = |why| ArgsError::BadName {
        what: "namespace",
        value: ns.to_string(),
        why,
    };
    let ns = if ns.starts_with('/') {
        ns.to_string()
    } else {
        format!("/{ns}")
    };
    if ns.len() > 1 && ns.ends_with('/') {
        return Err(bad("must not end with /"));
    }
    if ns.contains("//") {
        return Err(bad("must not contain //"));
    }
    if !ns
        .chars()
        .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '/')
    {
        return Err(bad("only letters, digits, _ and / are allowed"));
    }
    if ns
        .split('/')
        .any(|part| part.starts_with(|c: char| c.is_ascii_digit()))
    {
        return Err(bad("a part must not start with a digit"));
    }
    Ok(ns)
}

fn check_node_name(name: &str) -> Result<String, ArgsError> {
    let bad = |why| ArgsError::BadName {
        what: "node name",
        value: name.to_string(),
        why,
    };
    if name.is_empty() {
        return Err(bad("must not be empty"));
    }
    if !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
        return Err(bad("only letters, digits and _ are allowed"));
    }
    if name.starts_with(|c: char| c.is_ascii_digit()) {
        return Err(bad("must not start with a digit"));
    }
    Ok(name.to_string())
}

/// Resolves a topic name as rcl does: remapped first (a rule matches the name as written
/// or as resolved), then made absolute in the node's namespace.
pub fn resolve_topic(name: &str, namespace: &str, remaps: &[(String, String)]) -> String {
    let absolute = |n: &str| {
        if n.starts_with('/') {
            n.to_string()
        } else if namespace == "/" {
            format!("/{n}")
        } else {
            format!("{namespace}/{n}")
        }
    };
    let resolved = absolute(name);
    for (from, to) in remaps {
        if from == name || absolute(from) == resolved {
            return absolute(to);
        }
    }
    resolved
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args(s: &str) -> Vec<String> {
        s.split_whitespace().map(String::from).collect()
    }

    #[test]
    fn parses_a_full_ros_command_line() {
        let a = RosArgs::parse(args(
            "--ros-args --params-file a.yaml -p seed:=3 -r __ns:=/car1 -r __node:=road2 -r car_state:=/other --params-file b.yaml --log-level info",
        ))
        .expect("valid");
        assert_eq!(
            a.params_files,
            vec![PathBuf::from("a.yaml"), PathBuf::from("b.yaml")]
        );
        assert_eq!(a.overrides, vec!["seed:=3".to_string()]);
        assert_eq!(a.namespace.as_deref(), Some("/car1"));
        assert_eq!(a.node_name.as_deref(), Some("road2"));
        assert_eq!(
            a.remaps,
            vec![("car_state".to_string(), "/other".to_string())]
        );
    }

    #[test]
    fn refuses_what_rcl_would_refuse() {
        assert_eq!(
            RosArgs::parse(args("-p x:=1")),
            Err(ArgsError::Unexpected("-p".into()))
        );
        assert!(matches!(
            RosArgs::parse(args("--ros-args -p x")),
            Err(ArgsError::NotAnAssignment { .. })
        ));
        assert_eq!(
            RosArgs::parse(args("--ros-args --params-file")),
            Err(ArgsError::MissingValue("--params-file".into()))
        );
        assert!(matches!(
            RosArgs::parse(args("--ros-args -r __ns:=/a//b")),
            Err(ArgsError::BadName { .. })
        ));
        assert!(matches!(
            RosArgs::parse(args("--ros-args -r __node:=9x")),
            Err(ArgsError::BadName { .. })
        ));
        assert_eq!(
            RosArgs::parse(args("--ros-args --enclave /x")),
            Err(ArgsError::Unsupported("--enclave".into()))
        );
    }

    #[test]
    fn topics_resolve_in_the_namespace_and_follow_remaps() {
        let remaps = vec![("road_profile".to_string(), "measured_road".to_string())];
        assert_eq!(resolve_topic("car_state", "/", &[]), "/car_state");
        assert_eq!(resolve_topic("car_state", "/car1", &[]), "/car1/car_state");
        assert_eq!(resolve_topic("/clock", "/car1", &[]), "/clock");
        assert_eq!(
            resolve_topic("road_profile", "/car1", &remaps),
            "/car1/measured_road"
        );
        let absolute = vec![("/car1/car_state".to_string(), "/x".to_string())];
        assert_eq!(resolve_topic("car_state", "/car1", &absolute), "/x");
    }
}
