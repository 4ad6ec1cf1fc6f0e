//! The ROS 2 command line (`--ros-args ... [--]`) and ROS 2 name resolution.
//!
//! ros2-client parses none of this, but launch files and users pass it to every node:
//! `-r from:=to` remaps, `-r __node:=NAME`, `-r __ns:=/NS`, `-p name:=value`,
//! `--params-file FILE`, `--log-level LEVEL`. Rules follow rcl (`rcl/arguments.c`,
//! `rcl/remap.c`, `rcl/expand_topic_name.c`):
//! - any number of `--ros-args` blocks, each ended by `--` or the end of the line; everything
//!   outside them is the program's own and is handed back untouched, in order;
//! - a rule may be node-specific, `node:from:=to` (also `node:__ns:=...`, `-p node:name:=v`),
//!   applying only to a node whose name *in code* is `node`;
//! - remap `from` and `to` are expanded against the (remapped) node name and namespace, and
//!   the first rule whose expanded `from` equals the expanded name wins;
//! - `rostopic://` and `rosservice://` prefixes restrict a rule to topics or services.
//!
//! Unknown ROS arguments are an error naming them all, as in rclcpp; `--enclave` and the
//! log-file options are accepted with a warning, since this node has no security or file
//! logging to configure.

use std::path::PathBuf;

use super::param_value::{ParameterValue, ValueError};

/// A ROS log level from `--log-level`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum LogLevel {
    /// `unset`: inherit.
    Unset,
    /// `debug`.
    Debug,
    /// `info`.
    Info,
    /// `warn`.
    Warn,
    /// `error`.
    Error,
    /// `fatal` (the `log` crate has no fatal; maps to error).
    Fatal,
}

impl LogLevel {
    /// Parses a level name, case-insensitively, as rcutils does.
    pub fn parse(s: &str) -> Option<Self> {
        Some(match s.to_ascii_lowercase().as_str() {
            "unset" => LogLevel::Unset,
            "debug" => LogLevel::Debug,
            "info" => LogLevel::Info,
            "warn" | "warning" => LogLevel::Warn,
            "error" => LogLevel::Error,
            "fatal" => LogLevel::Fatal,
            _ => return None,
        })
    }

    /// The matching `log` crate filter.
    pub fn to_level_filter(self) -> log::LevelFilter {
        match self {
            LogLevel::Unset | LogLevel::Info => log::LevelFilter::Info,
            LogLevel::Debug => log::LevelFilter::Debug,
            LogLevel::Warn => log::LevelFilter::Warn,
            LogLevel::Error | LogLevel::Fatal => log::LevelFilter::Error,
        }
    }
}

/// Which names a remap rule applies to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RemapKind {
    /// Topics and services (no prefix).
    Any,
    /// Topics only (`rostopic://`).
    Topic,
    /// Services only (`rosservice://`).
    Service,
}

/// A `from:=to` name remap rule.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Remap {
    /// Node the rule is limited to (`node:from:=to`), by its name in code.
    pub node: Option<String>,
    /// Topic, service or both.
    pub kind: RemapKind,
    /// Name to match, before expansion (`chatter`, `~/x`, `/abs`).
    pub from: String,
    /// Replacement, before expansion.
    pub to: String,
}

/// A `-p [node:]name:=value` parameter override.
#[derive(Clone, Debug, PartialEq)]
pub struct ParamOverride {
    /// Node the override is limited to, by its name in code.
    pub node: Option<String>,
    /// Parameter name (dotted).
    pub name: String,
    /// Typed value.
    pub value: ParameterValue,
}

/// A `-r [node:]__node:=` or `__ns:=` rule.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct NodeRemap {
    /// Node the rule is limited to, by its name in code.
    pub node: Option<String>,
    /// The new name or namespace.
    pub value: String,
}

/// Everything the `--ros-args` blocks said, in command-line order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RosArgs {
    /// `-r __node:=NAME` rules.
    pub node_names: Vec<NodeRemap>,
    /// `-r __ns:=/NS` rules.
    pub namespaces: Vec<NodeRemap>,
    /// Name remaps.
    pub remaps: Vec<Remap>,
    /// `-p` overrides.
    pub params: Vec<ParamOverride>,
    /// `--params-file` files, in order (later ones override earlier ones).
    pub params_files: Vec<PathBuf>,
    /// `--log-level LEVEL` (the last one wins).
    pub log_level: Option<LogLevel>,
    /// `--log-level logger:=LEVEL`.
    pub logger_levels: Vec<(String, LogLevel)>,
    /// `--enable-rosout-logs` / `--disable-rosout-logs` (the last one wins).
    pub rosout_logs: Option<bool>,
    /// Accepted but ignored arguments, each with why (log these as warnings).
    pub warnings: Vec<String>,
}

/// A malformed `--ros-args` block.
#[derive(Debug, Clone, thiserror::Error, PartialEq, Eq)]
pub enum ArgsError {
    /// A flag given as the last argument, without its value.
    #[error("ROS argument `{0}` needs a value after it")]
    MissingValue(String),
    /// A remap or parameter rule without `:=`.
    #[error("ROS argument `{flag} {rule}` is not of the form `{form}`")]
    BadRule {
        /// `-r` or `-p`.
        flag: String,
        /// The rule given.
        rule: String,
        /// The expected form.
        form: &'static str,
    },
    /// A `-p` value that is not a parameter value.
    #[error("ROS argument `-p {name}:=...`: {source}")]
    BadValue {
        /// Parameter name.
        name: String,
        /// Why.
        source: ValueError,
    },
    /// A name in a rule is not a valid ROS name.
    #[error("ROS argument `{arg}`: {source}")]
    BadName {
        /// The argument.
        arg: String,
        /// Why.
        source: NameError,
    },
    /// An unknown log level.
    #[error("ROS argument `--log-level {0}`: unknown level (debug, info, warn, error, fatal)")]
    BadLogLevel(String),
    /// Arguments inside `--ros-args` that ROS does not know.
    #[error("unknown ROS arguments: {}", .0.join(" "))]
    Unknown(Vec<String>),
}

/// Splits `[node:]lhs:=rhs`; `None` without `:=`.
fn split_rule(rule: &str) -> Option<(Option<&str>, &str, &str)> {
    let (lhs, rhs) = rule.split_once(":=")?;
    // A `rostopic://` scheme has a colon of its own; any other colon ends a node prefix.
    let scheme_at = lhs.find("://");
    let colon = lhs
        .char_indices()
        .find(|&(i, c)| c == ':' && Some(i) != scheme_at)
        .map(|(i, _)| i);
    Some(match colon {
        Some(i) => (Some(&lhs[..i]), &lhs[i + 1..], rhs),
        None => (None, lhs, rhs),
    })
}

impl RosArgs {
    /// Splits `args` (without the program name) into ROS arguments and the program's own.
    pub fn parse<I, S>(args: I) -> Result<(RosArgs, Vec<String>), ArgsError>
    where
        I: IntoIterator<Item = S>,
        S: Into<String>,
    {
        let mut ros = RosArgs::default();
        let mut rest = Vec::new();
        let mut unknown = Vec::new();
        let mut it = args.into_iter().map(Into::into);
        let mut in_block = false;
        while let Some(arg) = it.next() {
            if !in_block {
                if arg == "--ros-args" {
                    in_block = true;
                } else {
                    rest.push(arg);
                }
                continue;
            }
            let mut value = |flag: &str| {
                it.next()
                    .ok_or_else(|| ArgsError::MissingValue(flag.into()))
            };
            match arg.as_str() {
                "--" => in_block = false,
                "--ros-args" => {}
                "-r" | "--remap" => {
                    let rule = value(&arg)?;
                    ros.add_remap(&arg, &rule)?;
                }
                "-p" | "--param" => {
                    let rule = value(&arg)?;
                    ros.add_param(&arg, &rule)?;
                }
                "--params-file" => ros.params_files.push(PathBuf::from(value(&arg)?)),
                "--log-level" => {
                    let v = value(&arg)?;
                    match v.split_once(":=") {
                        Some((logger, level)) => {
                            let level = LogLevel::parse(level)
                                .ok_or_else(|| ArgsError::BadLogLevel(v.clone()))?;
                            ros.logger_levels.push((logger.to_string(), level));
                        }
                        None => {
                            ros.log_level =
                                Some(LogLevel::parse(&v).ok_or(ArgsError::BadLogLevel(v))?)
                        }
                    }
                }
                "-e" | "--enclave" => {
                    let v = value(&arg)?;
                    ros.warnings.push(format!(
                        "ignoring `{arg} {v}`: this node has no DDS security"
                    ));
                }
                "--log-config-file" | "--log-file-name" => {
                    let v = value(&arg)?;
                    ros.warnings.push(format!(
                        "ignoring `{arg} {v}`: this node logs to stderr and rosout"
                    ));
                }
                "--enable-rosout-logs" => ros.rosout_logs = Some(true),
                "--disable-rosout-logs" => ros.rosout_logs = Some(false),
                "--enable-stdout-logs"
                | "--disable-stdout-logs"
                | "--enable-external-lib-logs"
                | "--disable-external-lib-logs" => ros
                    .warnings
                    .push(format!("ignoring `{arg}`: not configurable in this node")),
                _ => unknown.push(arg),
            }
        }
        if !unknown.is_empty() {
            return Err(ArgsError::Unknown(unknown));
        }
        Ok((ros, rest))
    }

    fn add_remap(&mut self, flag: &str, rule: &str) -> Result<(), ArgsError> {
        let bad = || ArgsError::BadRule {
            flag: flag.into(),
            rule: rule.into(),
            form: "[node:]from:=to",
        };
        let (node, from, to) = split_rule(rule).ok_or_else(bad)?;
        let name_err = |source| ArgsError::BadName {
            arg: format!("{flag} {rule}"),
            source,
        };
        if let Some(n) = node {
            validate_node_name(n).map_err(name_err)?;
        }
        let node = node.map(str::to_string);
        match from {
            "__node" | "__name" => {
                validate_node_name(to).map_err(name_err)?;
                self.node_names.push(NodeRemap {
                    node,
                    value: to.into(),
                });
            }
            "__ns" => {
                validate_namespace(to).map_err(name_err)?;
                self.namespaces.push(NodeRemap {
                    node,
                    value: to.into(),
                });
            }
            _ => {
                let (kind, from) = if let Some(f) = from.strip_prefix("rostopic://") {
                    (RemapKind::Topic, f)
                } else if let Some(f) = from.strip_prefix("rosservice://") {
                    (RemapKind::Service, f)
                } else {
                    (RemapKind::Any, from)
                };
                validate_topic_name(from).map_err(name_err)?;
                validate_topic_name(to).map_err(name_err)?;
                self.remaps.push(Remap {
                    node,
                    kind,
                    from: from.into(),
                    to: to.into(),
                });
            }
        }
        Ok(())
    }

    fn add_param(&mut self, flag: &str, rule: &str) -> Result<(), ArgsError> {
        let (lhs, rhs) = rule.split_once(":=").ok_or_else(|| ArgsError::BadRule {
            flag: flag.into(),
            rule: rule.into(),
            form: "[node:]name:=value",
        })?;
        let (node, name) = match lhs.split_once(':') {
            Some((n, p)) => (Some(n), p),
            None => (None, lhs),
        };
        validate_param_name(name).map_err(|source| ArgsError::BadName {
            arg: format!("{flag} {rule}"),
            source,
        })?;
        let value = ParameterValue::from_yaml_str(rhs).map_err(|source| ArgsError::BadValue {
            name: name.into(),
            source,
        })?;
        self.params.push(ParamOverride {
            node: node.map(str::to_string),
            name: name.into(),
            value,
        });
        Ok(())
    }

    /// `-p` overrides that apply to the node named `node_in_code`, in order.
    pub fn params_for<'a>(
        &'a self,
        node_in_code: &'a str,
    ) -> impl Iterator<Item = &'a ParamOverride> + 'a {
        self.params
            .iter()
            .filter(move |p| p.node.as_deref().is_none_or(|n| n == node_in_code))
    }
}

/// A name that ROS would reject.
#[derive(Debug, Clone, thiserror::Error, PartialEq, Eq)]
pub enum NameError {
    /// Empty name.
    #[error("empty {0} name")]
    Empty(&'static str),
    /// A character ROS does not allow.
    #[error("{kind} name `{name}` has the invalid character `{ch}` (allowed: letters, digits, `_`{extra})")]
    BadChar {
        /// Node, namespace, topic or parameter.
        kind: &'static str,
        /// The name.
        name: String,
        /// The character.
        ch: char,
        /// Kind-specific allowed extras.
        extra: &'static str,
    },
    /// A name token starting with a digit.
    #[error("{kind} name `{name}`: a name or part of a name must not start with a digit")]
    LeadingDigit {
        /// Node, namespace or topic.
        kind: &'static str,
        /// The name.
        name: String,
    },
    /// Empty token: `//`, or a trailing `/`.
    #[error("{kind} name `{name}` has an empty part (`//` or a trailing `/`)")]
    EmptyToken {
        /// Namespace or topic.
        kind: &'static str,
        /// The name.
        name: String,
    },
    /// A namespace without a leading `/`.
    #[error("namespace `{0}` must be absolute (start with `/`)")]
    RelativeNamespace(String),
    /// `~` not at the start, or not followed by `/`.
    #[error("name `{0}`: `~` is allowed only as the first character, followed by `/` or nothing")]
    MisplacedTilde(String),
    /// An unknown `{substitution}`.
    #[error("name `{0}` has an unknown or unclosed substitution (known: {{node}}, {{ns}}, {{namespace}})")]
    BadSubstitution(String),
}

fn token_ok(t: &str) -> bool {
    !t.starts_with(|c: char| c.is_ascii_digit())
}

/// Checks a node name: letters, digits and `_`, not starting with a digit.
pub fn validate_node_name(name: &str) -> Result<(), NameError> {
    if name.is_empty() {
        return Err(NameError::Empty("node"));
    }
    if let Some(ch) = name
        .chars()
        .find(|c| !(c.is_ascii_alphanumeric() || *c == '_'))
    {
        return Err(NameError::BadChar {
            kind: "node",
            name: name.into(),
            ch,
            extra: "",
        });
    }
    if !token_ok(name) {
        return Err(NameError::LeadingDigit {
            kind: "node",
            name: name.into(),
        });
    }
    Ok(())
}

/// Checks an absolute namespace (`/` or `/a/b`).
pub fn validate_namespace(ns: &str) -> Result<(), NameError> {
    if ns.is_empty() {
        return Err(NameError::Empty("namespace"));
    }
    if !ns.starts_with('/') {
        return Err(NameError::RelativeNamespace(ns.into()));
    }
    if ns == "/" {
        return Ok(());
    }
    if let Some(ch) = ns
        .chars()
        .find(|c| !(c.is_ascii_alphanumeric() || *c == '_' || *c == '/'))
    {
        return Err(NameError::BadChar {
            kind: "namespace",
            name: ns.into(),
            ch,
            extra: ", `/`",
        });
    }
    for t in ns[1..].split('/') {
        if t.is_empty() {
            return Err(NameError::EmptyToken {
                kind: "namespace",
                name: ns.into(),
            });
        }
        if !token_ok(t) {
            return Err(NameError::LeadingDigit {
                kind: "namespace",
                name: ns.into(),
            });
        }
    }
    Ok(())
}

/// Checks a topic or service name before expansion (relative, `~/...` or absolute,
/// with `{node}`/`{ns}` substitutions).
pub fn validate_topic_name(name: &str) -> Result<(), NameError> {
    if name.is_empty() {
        return Err(NameError::Empty("topic"));
    }
    if let Some(ch) = name
        .chars()
        .find(|c| !(c.is_ascii_alphanumeric() || matches!(c, '_' | '/' | '~' | '{' | '}')))
    {
        return Err(NameError::BadChar {
            kind: "topic",
            name: name.into(),
            ch,
            extra: ", `/`, a leading `~`, `{...}`",
        });
    }
    if name.rfind('~').is_some_and(|i| i != 0)
        || (name.starts_with('~') && name.len() > 1 && !name.starts_with("~/"))
    {
        return Err(NameError::MisplacedTilde(name.into()));
    }
    // Substitutions must be known and closed.
    let mut s = name;
    while let Some(i) = s.find(['{', '}']) {
        if &s[i..i + 1] == "}" {
            return Err(NameError::BadSubstitution(name.into()));
        }
        let Some(j) = s[i..].find('}') else {
            return Err(NameError::BadSubstitution(name.into()));
        };
        if !matches!(&s[i + 1..i + j], "node" | "ns" | "namespace") {
            return Err(NameError::BadSubstitution(name.into()));
        }
        s = &s[i + j + 1..];
    }
    if name == "~" {
        return Ok(());
    }
    let body = name.strip_prefix('~').unwrap_or(name);
    let body = body.strip_prefix('/').unwrap_or(body);
    for t in body.split('/') {
        if t.is_empty() {
            return Err(NameError::EmptyToken {
                kind: "topic",
                name: name.into(),
            });
        }
        if !token_ok(t) {
            return Err(NameError::LeadingDigit {
                kind: "topic",
                name: name.into(),
            });
        }
    }
    Ok(())
}

/// Checks a parameter name: dot-separated tokens of letters, digits and `_`.
pub fn validate_param_name(name: &str) -> Result<(), NameError> {
    if name.is_empty() {
        return Err(NameError::Empty("parameter"));
    }
    if let Some(ch) = name
        .chars()
        .find(|c| !(c.is_ascii_alphanumeric() || *c == '_' || *c == '.'))
    {
        return Err(NameError::BadChar {
            kind: "parameter",
            name: name.into(),
            ch,
            extra: ", `.`",
        });
    }
    if name.split('.').any(str::is_empty) {
        return Err(NameError::EmptyToken {
            kind: "parameter",
            name: name.into(),
        });
    }
    Ok(())
}

/// Expands a topic or service name to a fully qualified one (rcl_expand_topic_name):
/// `{node}` and `{ns}` substituted, `~` to `/ns/node`, relative names prefixed by the namespace.
pub fn expand_name(name: &str, node: &str, namespace: &str) -> Result<String, NameError> {
    validate_topic_name(name)?;
    let ns = namespace.trim_end_matches('/');
    let name = name
        .replace("{node}", node)
        .replace("{namespace}", namespace)
        .replace("{ns}", namespace);
    let expanded = if let Some(rest) = name.strip_prefix('~') {
        format!("{ns}/{node}{rest}")
    } else if name.starts_with('/') {
        name
    } else {
        format!("{ns}/{name}")
    };
    // Substituting a root namespace may leave `//` (or `///`).
    let mut out = expanded;
    while out.contains("//") {
        out = out.replace("//", "/");
    }
    Ok(out)
}

/// A node's final name and namespace, and its remap rules: resolves names as rcl does.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct NameResolver {
    node_name: String,
    namespace: String,
    remaps: Vec<Remap>,
}

impl NameResolver {
    /// Applies `__node`/`__ns` rules (the last matching one wins, as in rcl) to the node named
    /// `node_in_code` in `namespace_in_code`, and keeps the remaps that apply to it.
    pub fn new(
        node_in_code: &str,
        namespace_in_code: &str,
        args: &RosArgs,
    ) -> Result<Self, NameError> {
        validate_node_name(node_in_code)?;
        validate_namespace(namespace_in_code)?;
        let applies = |n: &Option<String>| n.as_deref().is_none_or(|n| n == node_in_code);
        let pick = |rules: &[NodeRemap], default: &str| {
            rules
                .iter()
                .rev()
                .find(|r| applies(&r.node))
                .map_or(default.to_string(), |r| r.value.clone())
        };
        Ok(NameResolver {
            node_name: pick(&args.node_names, node_in_code),
            namespace: pick(&args.namespaces, namespace_in_code),
            remaps: args
                .remaps
                .iter()
                .filter(|r| applies(&r.node))
                .cloned()
                .collect(),
        })
    }

    /// The node's name after `__node` remapping.
    pub fn node_name(&self) -> &str {
        &self.node_name
    }

    /// The node's namespace after `__ns` remapping.
    pub fn namespace(&self) -> &str {
        &self.namespace
    }

    /// `/ns/node`, the key parameter files are matched against.
    pub fn fully_qualified_node_name(&self) -> String {
        format!(
            "{}/{}",
            self.namespace.trim_end_matches('/'),
            self.node_name
        )
    }

    fn resolve(&self, name: &str, kind: RemapKind) -> Result<String, NameError> {
        let expanded = expand_name(name, &self.node_name, &self.namespace)?;
        for r in &self.remaps {
            if r.kind != RemapKind::Any && r.kind != kind {
                continue;
            }
            if expand_name(&r.from, &self.node_name, &self.namespace)? == expanded {
                return expand_name(&r.to, &self.node_name, &self.namespace);
            }
        }
        Ok(expanded)
    }

    /// The fully qualified, remapped name of a topic.
    pub fn resolve_topic(&self, name: &str) -> Result<String, NameError> {
        self.resolve(name, RemapKind::Topic)
    }

    /// The fully qualified, remapped name of a service.
    pub fn resolve_service(&self, name: &str) -> Result<String, NameError> {
        self.resolve(name, RemapKind::Service)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(s: &str) -> Result<(RosArgs, Vec<String>), ArgsError> {
        RosArgs::parse(s.split_whitespace())
    }

    #[test]
    fn non_ros_args_come_back_untouched_around_blocks() {
        let (ros, rest) =
            parse("in.bag --ros-args -r a:=b -- --out x.mcap --ros-args -p sim.rate_hz:=30")
                .unwrap();
        assert_eq!(rest, ["in.bag", "--out", "x.mcap"]);
        assert_eq!(ros.remaps.len(), 1);
        assert_eq!(ros.params[0].name, "sim.rate_hz");
        // A block without `--` runs to the end: `--verbose` is inside it, so it is unknown.
        let err = parse("--ros-args -p a:=1 --verbose").unwrap_err();
        assert_eq!(err, ArgsError::Unknown(vec!["--verbose".into()]));
        let (ros, rest) = parse("--ros-args -p a:=1 -- --verbose -- x").unwrap();
        assert_eq!(rest, ["--verbose", "--", "x"]);
        assert_eq!(ros.params[0].value, ParameterValue::Integer(1));
    }

    #[test]
    fn every_rule_kind_is_parsed() {
        let (ros, rest) = parse(
            "--ros-args -r __node:=dancer2 --remap __ns:=/two -r cloth/points:=/out \
             -p integrator:=rk4 --param cloth.mass:=0.3 --params-file a.yaml \
             --params-file b.yaml --log-level debug --log-level rcl:=warn -e /enc \
             --disable-rosout-logs",
        )
        .unwrap();
        assert!(rest.is_empty());
        assert_eq!(ros.node_names[0].value, "dancer2");
        assert_eq!(ros.namespaces[0].value, "/two");
        assert_eq!(
            ros.remaps,
            [Remap {
                node: None,
                kind: RemapKind::Any,
                from: "cloth/points".into(),
                to: "/out".into()
            }]
        );
        assert_eq!(ros.params[0].value, ParameterValue::String("rk4".into()));
        assert_eq!(ros.params[1].value, ParameterValue::Double(0.3));
        assert_eq!(
            ros.params_files,
            [PathBuf::from("a.yaml"), PathBuf::from("b.yaml")]
        );
        assert_eq!(ros.log_level, Some(LogLevel::Debug));
        assert_eq!(ros.logger_levels, [("rcl".to_string(), LogLevel::Warn)]);
        assert_eq!(ros.rosout_logs, Some(false));
        assert_eq!(ros.warnings.len(), 1, "{:?}", ros.warnings);
    }

    #[test]
    fn node_prefixed_and_scheme_rules() {
        let (ros, _) = parse(
            "--ros-args -r other:__node:=x -r cloth_sim:rostopic://a:=b \
             -r rosservice://s:=t -p other:p:=1",
        )
        .unwrap();
        assert_eq!(ros.node_names[0].node.as_deref(), Some("other"));
        assert_eq!(ros.remaps[0].node.as_deref(), Some("cloth_sim"));
        assert_eq!(ros.remaps[0].kind, RemapKind::Topic);
        assert_eq!(ros.remaps[0].from, "a");
        assert_eq!(ros.remaps[1].node, None);
        assert_eq!(ros.remaps[1].kind, RemapKind::Service);
        assert_eq!(ros.params_for("cloth_sim").count(), 0);
        assert_eq!(ros.params_for("other").count(), 1);
        let r = NameResolver::new("cloth_sim", "/", &ros).unwrap();
        assert_eq!(
            r.node_name(),
            "cloth_sim",
            "a rule for `other` must not rename us"
        );
        assert_eq!(r.resolve_topic("a").unwrap(), "/b");
        assert_eq!(r.resolve_service("a").unwrap(), "/a");
        assert_eq!(r.resolve_service("s").unwrap(), "/t");
        assert_eq!(r.resolve_topic("s").unwrap(), "/s");
    }

    #[test]
    fn malformed_rules_name_the_problem() {
        assert_eq!(
            parse("--ros-args -r").unwrap_err(),
            ArgsError::MissingValue("-r".into())
        );
        let e = parse("--ros-args -r nocolon").unwrap_err();
        assert!(e.to_string().contains("[node:]from:=to"), "{e}");
        let e = parse("--ros-args -r __ns:=relative").unwrap_err();
        assert!(e.to_string().contains("must be absolute"), "{e}");
        let e = parse("--ros-args -r __node:=bad-name").unwrap_err();
        assert!(e.to_string().contains("`-`"), "{e}");
        let e = parse("--ros-args -p x:=[1,2.0]").unwrap_err();
        assert!(e.to_string().contains("-p x:="), "{e}");
        let e = parse("--ros-args --log-level loud").unwrap_err();
        assert!(e.to_string().contains("loud"), "{e}");
        let e = parse("--ros-args --foo -x").unwrap_err();
        assert_eq!(e.to_string(), "unknown ROS arguments: --foo -x");
        let e = parse("--ros-args -r a//b:=c").unwrap_err();
        assert!(e.to_string().contains("empty part"), "{e}");
    }

    #[test]
    fn names_expand_per_ros2_rules() {
        assert_eq!(expand_name("points", "n", "/ns").unwrap(), "/ns/points");
        assert_eq!(expand_name("points", "n", "/").unwrap(), "/points");
        assert_eq!(expand_name("~/reset", "n", "/a/b").unwrap(), "/a/b/n/reset");
        assert_eq!(expand_name("~/reset", "n", "/").unwrap(), "/n/reset");
        assert_eq!(expand_name("~", "n", "/a").unwrap(), "/a/n");
        assert_eq!(expand_name("/tf", "n", "/a").unwrap(), "/tf");
        assert_eq!(expand_name("{node}/x", "n", "/a").unwrap(), "/a/n/x");
        assert_eq!(expand_name("/{ns}/x", "n", "/a").unwrap(), "/a/x");
        assert_eq!(expand_name("/{ns}/x", "n", "/").unwrap(), "/x");
        for bad in [
            "", "a/", "/a//b", "1a", "a/~", "~x", "a b", "{bogus}", "{node",
        ] {
            assert!(
                expand_name(bad, "n", "/").is_err(),
                "{bad:?} must be rejected"
            );
        }
    }

    #[test]
    fn remaps_match_relative_and_absolute_from() {
        let (ros, _) = parse(
            "--ros-args -r __ns:=/two -r cloth/points:=pts -r /two/cloth/markers:=/m \
             -r ~/reset:=~/go -r /tf:=tf",
        )
        .unwrap();
        let r = NameResolver::new("cloth_sim", "/", &ros).unwrap();
        assert_eq!(r.namespace(), "/two");
        assert_eq!(r.fully_qualified_node_name(), "/two/cloth_sim");
        assert_eq!(r.resolve_topic("cloth/points").unwrap(), "/two/pts");
        assert_eq!(r.resolve_topic("cloth/markers").unwrap(), "/m");
        assert_eq!(r.resolve_service("~/reset").unwrap(), "/two/cloth_sim/go");
        assert_eq!(r.resolve_topic("/tf").unwrap(), "/two/tf");
        assert_eq!(r.resolve_topic("/diagnostics").unwrap(), "/diagnostics");
        // A relative `from` is expanded in our namespace: it must not catch `/cloth/points`.
        assert_eq!(r.resolve_topic("/cloth/points").unwrap(), "/cloth/points");
    }

    #[test]
    fn first_matching_remap_wins_and_last_node_rename_wins() {
        let (ros, _) = parse("--ros-args -r a:=b -r a:=c -r __node:=x -r __node:=y").unwrap();
        let r = NameResolver::new("cloth_sim", "/", &ros).unwrap();
        assert_eq!(r.resolve_topic("a").unwrap(), "/b");
        assert_eq!(r.node_name(), "y");
    }

    #[test]
    fn service_names_follow_node_namespace_and_service_remaps() {
        let (ros, _) = parse(
            "--ros-args -r __ns:=/a -r __node:=b -r ~/reset:=/x/reset \
             -r rosservice://~/list_parameters:=/p/list -r /a/b/get_parameters:=get \
             -r rostopic://~/pause:=/not/for/services",
        )
        .unwrap();
        let r = NameResolver::new("cloth_sim", "/", &ros).unwrap();
        assert_eq!(r.resolve_service("~/reset").unwrap(), "/x/reset");
        assert_eq!(r.resolve_service("~/pause").unwrap(), "/a/b/pause");
        assert_eq!(r.resolve_service("~/list_parameters").unwrap(), "/p/list");
        // An absolute `from` matches the expanded name; a relative `to` lands in the namespace.
        assert_eq!(r.resolve_service("~/get_parameters").unwrap(), "/a/get");
        assert_eq!(
            r.resolve_service("~/set_parameters").unwrap(),
            "/a/b/set_parameters"
        );
        // A rule written for the node's name in code does not follow a rename of the node.
        let (ros, _) = parse("--ros-args -r __node:=b -r /cloth_sim/reset:=/old").unwrap();
        let r = NameResolver::new("cloth_sim", "/", &ros).unwrap();
        assert_eq!(r.resolve_service("~/reset").unwrap(), "/b/reset");
        // Rules for another node leave ours alone.
        let (ros, _) = parse("--ros-args -r other:~/reset:=/x").unwrap();
        let r = NameResolver::new("cloth_sim", "/", &ros).unwrap();
        assert_eq!(r.resolve_service("~/reset").unwrap(), "/cloth_sim/reset");
    }
}
