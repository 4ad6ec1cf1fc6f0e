//! Declared, typed parameters, served over the six `rcl_interfaces` services.
//!
//! `ros2-client` has a parameter server, but its `describe_parameters` answers a stub (no
//! description, no ranges), so `ros2 param describe` says nothing useful and rqt_reconfigure
//! shows no sliders. This module replaces it:
//!
//! - [`ParameterSpec`] declares one parameter: name, type, default, description, numeric range,
//!   allowed strings, read-only flag.
//! - [`ParameterStore`] holds the values and enforces the specs (no DDS, unit-testable): a set
//!   with an unknown name, a wrong type, a value out of range or a read-only target is refused
//!   with a reason that names the parameter and what is allowed, and an application validator
//!   sees the whole proposed state for cross-parameter checks. An atomic set is all or
//!   nothing.
//! - [`ParameterServer`] serves `list_parameters`, `get_parameters`, `get_parameter_types`,
//!   `set_parameters`, `set_parameters_atomically` and `describe_parameters` under the node's
//!   name and publishes `/parameter_events` on every change. The node loop calls
//!   [`ParameterServer::poll`], which answers what is pending without blocking and returns the
//!   names whose value changed.
//!
//! The node must be created with [`node_options`] (ros2-client's own parameter services off),
//! or both servers would answer every request.
//!
//! Wire types are `ros2-client`'s `rcl_interfaces` / `parameters::raw` structs: their field
//! order was checked against Jazzy's `.msg`/`.srv` files (including `ParameterDescriptor`'s
//! `dynamic_typing` before the two range sequences), which is all CDR depends on.
//!
//! Two deliberate leniencies, for `ros2 param set` and YAML users: an integer is accepted for
//! a double parameter (and an integer array for a double array), converted exactly; and a set
//! that leaves the value unchanged succeeds without an event.

use std::collections::BTreeMap;
use std::fmt;

use log::warn;
use ros2_client::{
    builtin_interfaces,
    parameters::raw,
    rcl_interfaces::{
        DescribeParametersRequest, DescribeParametersResponse, GetParameterTypesRequest,
        GetParameterTypesResponse, GetParametersRequest, GetParametersResponse,
        ListParametersRequest, ListParametersResponse, ListParametersResult,
        SetParametersAtomicallyResponse, SetParametersRequest, SetParametersResponse,
    },
    MessageTypeName, Node, NodeOptions, Publisher, Server,
};

use super::services::{
    create_service, plain_resolver, serve, ServiceSetupError, MAX_REQUESTS_PER_POLL,
};
use super::{names, qos};
use crate::ros::args::NameResolver;

/// A parameter's value: the one type of the ROS layer, shared with the command line and
/// parameter files ([`crate::ros::param_value`]); this module adds its wire form and kind.
pub use crate::ros::param_value::ParameterValue;

/// A parameter's type, with the codes of `rcl_interfaces/msg/ParameterType`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[allow(missing_docs)]
pub enum ParameterKind {
    Bool = 1,
    Integer = 2,
    Double = 3,
    String = 4,
    ByteArray = 5,
    BoolArray = 6,
    IntegerArray = 7,
    DoubleArray = 8,
    StringArray = 9,
}

/// `rcl_interfaces/msg/ParameterType.PARAMETER_NOT_SET`.
pub const PARAMETER_NOT_SET: u8 = 0;

impl ParameterKind {
    /// The `ParameterType` code on the wire.
    pub const fn code(self) -> u8 {
        self as u8
    }

    /// The type's name as `ros2 param` prints it (`double`, `string array`, ...).
    pub const fn name(self) -> &'static str {
        match self {
            ParameterKind::Bool => "boolean",
            ParameterKind::Integer => "integer",
            ParameterKind::Double => "double",
            ParameterKind::String => "string",
            ParameterKind::ByteArray => "byte array",
            ParameterKind::BoolArray => "boolean array",
            ParameterKind::IntegerArray => "integer array",
            ParameterKind::DoubleArray => "double array",
            ParameterKind::StringArray => "string array",
        }
    }
}

impl fmt::Display for ParameterKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl ParameterValue {
    /// The value's type.
    pub fn kind(&self) -> ParameterKind {
        match self {
            ParameterValue::Bool(_) => ParameterKind::Bool,
            ParameterValue::Integer(_) => ParameterKind::Integer,
            ParameterValue::Double(_) => ParameterKind::Double,
            ParameterValue::String(_) => ParameterKind::String,
            ParameterValue::ByteArray(_) => ParameterKind::ByteArray,
            ParameterValue::BoolArray(_) => ParameterKind::BoolArray,
            ParameterValue::IntegerArray(_) => ParameterKind::IntegerArray,
            ParameterValue::DoubleArray(_) => ParameterKind::DoubleArray,
            ParameterValue::StringArray(_) => ParameterKind::StringArray,
        }
    }

    /// Decodes a wire value; `Ok(None)` for `NOT_SET`, `Err(code)` for an unknown type code.
    pub fn from_wire(value: raw::ParameterValue) -> Result<Option<ParameterValue>, u8> {
        Ok(Some(match value.ptype {
            PARAMETER_NOT_SET => return Ok(None),
            1 => ParameterValue::Bool(value.boolean_value),
            2 => ParameterValue::Integer(value.int_value),
            3 => ParameterValue::Double(value.double_value),
            4 => ParameterValue::String(value.string_value),
            5 => ParameterValue::ByteArray(value.byte_array),
            6 => ParameterValue::BoolArray(value.bool_array),
            7 => ParameterValue::IntegerArray(value.int_array),
            8 => ParameterValue::DoubleArray(value.double_array),
            9 => ParameterValue::StringArray(value.string_array),
            code => return Err(code),
        }))
    }

    /// Encodes `value` for the wire; `None` is `NOT_SET`.
    pub fn to_wire(value: Option<&ParameterValue>) -> raw::ParameterValue {
        let mut wire = raw::ParameterValue {
            ptype: value.map_or(PARAMETER_NOT_SET, |v| v.kind().code()),
            boolean_value: false,
            int_value: 0,
            double_value: 0.0,
            string_value: String::new(),
            byte_array: Vec::new(),
            bool_array: Vec::new(),
            int_array: Vec::new(),
            double_array: Vec::new(),
            string_array: Vec::new(),
        };
        match value.cloned() {
            None => {}
            Some(ParameterValue::Bool(b)) => wire.boolean_value = b,
            Some(ParameterValue::Integer(i)) => wire.int_value = i,
            Some(ParameterValue::Double(d)) => wire.double_value = d,
            Some(ParameterValue::String(s)) => wire.string_value = s,
            Some(ParameterValue::ByteArray(a)) => wire.byte_array = a,
            Some(ParameterValue::BoolArray(a)) => wire.bool_array = a,
            Some(ParameterValue::IntegerArray(a)) => wire.int_array = a,
            Some(ParameterValue::DoubleArray(a)) => wire.double_array = a,
            Some(ParameterValue::StringArray(a)) => wire.string_array = a,
        }
        wire
    }
}

impl From<bool> for ParameterValue {
    fn from(v: bool) -> Self {
        ParameterValue::Bool(v)
    }
}
impl From<i64> for ParameterValue {
    fn from(v: i64) -> Self {
        ParameterValue::Integer(v)
    }
}
impl From<i32> for ParameterValue {
    fn from(v: i32) -> Self {
        ParameterValue::Integer(v.into())
    }
}
impl From<f64> for ParameterValue {
    fn from(v: f64) -> Self {
        ParameterValue::Double(v)
    }
}
impl From<&str> for ParameterValue {
    fn from(v: &str) -> Self {
        ParameterValue::String(v.to_string())
    }
}
impl From<String> for ParameterValue {
    fn from(v: String) -> Self {
        ParameterValue::String(v)
    }
}
impl From<Vec<f64>> for ParameterValue {
    fn from(v: Vec<f64>) -> Self {
        ParameterValue::DoubleArray(v)
    }
}
impl From<Vec<i64>> for ParameterValue {
    fn from(v: Vec<i64>) -> Self {
        ParameterValue::IntegerArray(v)
    }
}
impl From<Vec<String>> for ParameterValue {
    fn from(v: Vec<String>) -> Self {
        ParameterValue::StringArray(v)
    }
}

/// `rcl_interfaces/msg/FloatingPointRange`: `from..=to`, in multiples of `step` from `from`
/// (`step` 0: any value).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FloatRange {
    /// Lowest allowed value.
    pub from: f64,
    /// Highest allowed value.
    pub to: f64,
    /// Spacing of allowed values from `from`; 0 for a continuous range.
    pub step: f64,
}

/// `rcl_interfaces/msg/IntegerRange`: `from..=to`, in multiples of `step` from `from`
/// (`step` 0: any value).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct IntegerRange {
    /// Lowest allowed value.
    pub from: i64,
    /// Highest allowed value.
    pub to: i64,
    /// Spacing of allowed values from `from`; 0 for any integer.
    pub step: i64,
}

/// The numeric range of a parameter.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum NumericRange {
    /// For `double` and `double array` parameters (applied to each element of an array).
    Float(FloatRange),
    /// For `integer` and `integer array` parameters (applied to each element of an array).
    Integer(IntegerRange),
}

impl FloatRange {
    fn contains(&self, v: f64) -> bool {
        if !(self.from <= v && v <= self.to) {
            return false; // also refuses NaN
        }
        if self.step == 0.0 || v == self.from || v == self.to {
            return true;
        }
        // rclcpp's test: the value sits on the grid from `from`, up to rounding.
        let n = (v - self.from) / self.step;
        (n - n.round()).abs() <= 1e-6
    }
}

impl IntegerRange {
    fn contains(&self, v: i64) -> bool {
        self.from <= v
            && v <= self.to
            && (self.step == 0 || v == self.to || (v - self.from) % self.step == 0)
    }
}

impl fmt::Display for NumericRange {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            NumericRange::Float(r) if r.step == 0.0 => write!(f, "[{}, {}]", r.from, r.to),
            NumericRange::Float(r) => write!(f, "[{}, {}] in steps of {}", r.from, r.to, r.step),
            NumericRange::Integer(r) if r.step == 0 => write!(f, "[{}, {}]", r.from, r.to),
            NumericRange::Integer(r) => {
                write!(f, "[{}, {}] in steps of {}", r.from, r.to, r.step)
            }
        }
    }
}

/// Declaration of one parameter: everything `describe_parameters` serves and the store checks.
///
/// ```
/// use cloth_sim::ros::dds::parameters::ParameterSpec;
/// let rate = ParameterSpec::new("sim.rate_hz", 60.0, "Frames published per second [Hz]")
///     .float_range(1.0, 240.0, 0.0);
/// let integrator = ParameterSpec::new("integrator", "fb_euler", "Time integrator")
///     .choices(&["fb_euler", "euler", "rk4"]);
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct ParameterSpec {
    /// Full dotted name (`sim.rate_hz`).
    pub name: String,
    /// Human description, with the unit (served as `ParameterDescriptor.description`).
    pub description: String,
    /// The type; a set of another type is refused.
    pub kind: ParameterKind,
    /// The value before any override or set.
    pub default: ParameterValue,
    /// Allowed numeric range (served as `floating_point_range` / `integer_range`).
    pub range: Option<NumericRange>,
    /// Allowed values of a `string` parameter (or of each element of a `string array`);
    /// empty means any.
    pub choices: Vec<String>,
    /// Settable only at start-up (overrides), not over the services.
    pub read_only: bool,
    /// Further constraints in plain words (served with the choices as
    /// `additional_constraints`).
    pub additional_constraints: String,
}

impl ParameterSpec {
    /// A parameter of `default`'s type, with no range, writable.
    pub fn new(
        name: impl Into<String>,
        default: impl Into<ParameterValue>,
        description: impl Into<String>,
    ) -> Self {
        let default = default.into();
        ParameterSpec {
            name: name.into(),
            description: description.into(),
            kind: default.kind(),
            default,
            range: None,
            choices: Vec::new(),
            read_only: false,
            additional_constraints: String::new(),
        }
    }

    /// Restricts a double parameter to `from..=to` (`step` 0: continuous).
    pub fn float_range(mut self, from: f64, to: f64, step: f64) -> Self {
        self.range = Some(NumericRange::Float(FloatRange { from, to, step }));
        self
    }

    /// Restricts an integer parameter to `from..=to` (`step` 0: any integer).
    pub fn integer_range(mut self, from: i64, to: i64, step: i64) -> Self {
        self.range = Some(NumericRange::Integer(IntegerRange { from, to, step }));
        self
    }

    /// Restricts a string parameter to these values.
    pub fn choices(mut self, choices: &[&str]) -> Self {
        self.choices = choices.iter().map(|c| c.to_string()).collect();
        self
    }

    /// Makes the parameter read-only over the services.
    pub fn read_only(mut self) -> Self {
        self.read_only = true;
        self
    }

    /// Adds a plain-words constraint to the descriptor.
    pub fn constraints(mut self, text: impl Into<String>) -> Self {
        self.additional_constraints = text.into();
        self
    }

    /// What is allowed, in words, for rejection reasons: "a double in [1, 240]".
    pub fn allowed(&self) -> String {
        let mut text = format!("{} {}", article(self.kind), self.kind);
        if let Some(range) = &self.range {
            text += &format!(" in {range}");
        }
        if !self.choices.is_empty() {
            text += &format!(" (one of: {})", self.choices.join(", "));
        }
        text
    }

    /// The `rcl_interfaces/msg/ParameterDescriptor` served for this parameter.
    pub fn descriptor(&self) -> raw::ParameterDescriptor {
        let (floating_point_range, integer_range) = match self.range {
            Some(NumericRange::Float(r)) => (
                vec![raw::FloatingPointRange {
                    from_value: r.from,
                    to_value: r.to,
                    step: r.step,
                }],
                vec![],
            ),
            Some(NumericRange::Integer(r)) => (
                vec![],
                vec![raw::IntegerRange {
                    from_value: r.from,
                    to_value: r.to,
                    step: r.step,
                }],
            ),
            None => (vec![], vec![]),
        };
        let mut constraints = self.additional_constraints.clone();
        if !self.choices.is_empty() {
            if !constraints.is_empty() {
                constraints += "; ";
            }
            constraints += &format!("one of: {}", self.choices.join(", "));
        }
        raw::ParameterDescriptor {
            name: self.name.clone(),
            r#type: self.kind.code(),
            description: self.description.clone(),
            additional_constraints: constraints,
            read_only: self.read_only,
            dynamic_typing: false,
            floating_point_range,
            integer_range,
        }
    }

    /// Converts `value` to this parameter's type where that is exact (integer to double), or
    /// says why it does not fit: wrong type, out of range, not one of the choices.
    pub fn check(&self, value: ParameterValue) -> Result<ParameterValue, String> {
        let name = &self.name;
        let value = match (self.kind, value) {
            (ParameterKind::Double, ParameterValue::Integer(i)) => {
                ParameterValue::Double(exact_f64(i).ok_or_else(|| {
                    format!("parameter '{name}': integer {i} has no exact double value")
                })?)
            }
            (ParameterKind::DoubleArray, ParameterValue::IntegerArray(a)) => {
                let converted: Option<Vec<f64>> = a.iter().map(|&i| exact_f64(i)).collect();
                ParameterValue::DoubleArray(converted.ok_or_else(|| {
                    format!("parameter '{name}': an integer element has no exact double value")
                })?)
            }
            // An empty array carries no element type (`[]` in YAML): it is an empty array of
            // whatever array type the parameter has.
            (ParameterKind::BoolArray, v) if v.is_empty_array() => {
                ParameterValue::BoolArray(vec![])
            }
            (ParameterKind::IntegerArray, v) if v.is_empty_array() => {
                ParameterValue::IntegerArray(vec![])
            }
            (ParameterKind::DoubleArray, v) if v.is_empty_array() => {
                ParameterValue::DoubleArray(vec![])
            }
            (ParameterKind::StringArray, v) if v.is_empty_array() => {
                ParameterValue::StringArray(vec![])
            }
            (ParameterKind::ByteArray, v) if v.is_empty_array() => {
                ParameterValue::ByteArray(vec![])
            }
            (_, value) => value,
        };
        if value.kind() != self.kind {
            return Err(format!(
                "parameter '{name}' is of type {}, cannot set it to {} {}; allowed: {}",
                self.kind,
                article(value.kind()),
                value.kind(),
                self.allowed()
            ));
        }
        let fits = match (&self.range, &value) {
            (Some(NumericRange::Float(r)), ParameterValue::Double(d)) => r.contains(*d),
            (Some(NumericRange::Float(r)), ParameterValue::DoubleArray(a)) => {
                a.iter().all(|d| r.contains(*d))
            }
            (Some(NumericRange::Integer(r)), ParameterValue::Integer(i)) => r.contains(*i),
            (Some(NumericRange::Integer(r)), ParameterValue::IntegerArray(a)) => {
                a.iter().all(|i| r.contains(*i))
            }
            _ => true,
        };
        let chosen = self.choices.is_empty()
            || match &value {
                ParameterValue::String(s) => self.choices.contains(s),
                ParameterValue::StringArray(a) => a.iter().all(|s| self.choices.contains(s)),
                _ => true,
            };
        if fits && chosen {
            Ok(value)
        } else {
            Err(format!(
                "parameter '{name}' = {value} is not allowed: expected {}",
                self.allowed()
            ))
        }
    }

    /// Checks the spec itself: a valid name, a range of the right kind with `from <= to` and
    /// `step >= 0`, and a default that passes [`check`](Self::check).
    fn validate(&self) -> Result<(), String> {
        if !valid_parameter_name(&self.name) {
            return Err(
                "a parameter name is dot-separated tokens of letters, digits and \
                        underscores, starting with a letter"
                    .to_string(),
            );
        }
        match (&self.range, self.kind) {
            (None, _) => {}
            (Some(NumericRange::Float(r)), ParameterKind::Double | ParameterKind::DoubleArray) => {
                if !(r.from <= r.to && r.step >= 0.0 && r.step.is_finite()) {
                    return Err(format!(
                        "bad floating-point range {}",
                        NumericRange::Float(*r)
                    ));
                }
            }
            (
                Some(NumericRange::Integer(r)),
                ParameterKind::Integer | ParameterKind::IntegerArray,
            ) => {
                if !(r.from <= r.to && r.step >= 0) {
                    return Err(format!("bad integer range {}", NumericRange::Integer(*r)));
                }
            }
            (Some(range), kind) => {
                return Err(format!(
                    "range {range} does not apply to a {kind} parameter"
                ))
            }
        }
        if !self.choices.is_empty()
            && !matches!(
                self.kind,
                ParameterKind::String | ParameterKind::StringArray
            )
        {
            return Err(format!("choices do not apply to a {} parameter", self.kind));
        }
        self.check(self.default.clone())
            .map(|_| ())
            .map_err(|reason| format!("default value: {reason}"))
    }
}

fn article(kind: ParameterKind) -> &'static str {
    match kind {
        ParameterKind::Integer => "an",
        _ => "a",
    }
}

/// `i` as a double if the conversion is exact (|i| <= 2^53 always is).
fn exact_f64(i: i64) -> Option<f64> {
    let d = i as f64;
    (d as i64 == i && d.abs() < 9.2e18).then_some(d)
}

/// rcl's rule for parameter names, with `.` separating tokens.
fn valid_parameter_name(name: &str) -> bool {
    !name.is_empty()
        && name.split('.').all(|token| {
            token.starts_with(|c: char| c.is_ascii_alphabetic())
                && token.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
        })
}

/// A bad declaration or start-up value.
#[derive(Debug, thiserror::Error)]
pub enum ParameterError {
    /// A spec is inconsistent (bad name, bad range, default outside its own range).
    #[error("parameter '{name}' is declared wrongly: {reason}")]
    BadSpec {
        /// The parameter.
        name: String,
        /// What is wrong.
        reason: String,
    },
    /// Two specs share a name.
    #[error("parameter '{name}' is declared twice")]
    Duplicate {
        /// The parameter.
        name: String,
    },
    /// A start-up value (`-p`, parameter file) does not fit its spec.
    #[error("invalid start-up value: {reason}")]
    BadOverride {
        /// The parameter.
        name: String,
        /// Why, naming the parameter and what is allowed.
        reason: String,
    },
    /// The application validator refused the start-up values as a whole.
    #[error("invalid start-up values: {reason}")]
    Rejected {
        /// The validator's reason.
        reason: String,
    },
}

/// The current (or proposed) value of every declared parameter, with typed getters.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ParameterValues(BTreeMap<String, ParameterValue>);

impl ParameterValues {
    /// The value of `name`, if declared.
    pub fn get(&self, name: &str) -> Option<&ParameterValue> {
        self.0.get(name)
    }

    /// A `double` (or `integer`) parameter as `f64`.
    pub fn f64(&self, name: &str) -> Option<f64> {
        match self.0.get(name)? {
            ParameterValue::Double(d) => Some(*d),
            ParameterValue::Integer(i) => Some(*i as f64),
            _ => None,
        }
    }

    /// An `integer` parameter.
    pub fn i64(&self, name: &str) -> Option<i64> {
        match self.0.get(name)? {
            ParameterValue::Integer(i) => Some(*i),
            _ => None,
        }
    }

    /// A `boolean` parameter.
    pub fn bool(&self, name: &str) -> Option<bool> {
        match self.0.get(name)? {
            ParameterValue::Bool(b) => Some(*b),
            _ => None,
        }
    }

    /// A `string` parameter.
    pub fn str(&self, name: &str) -> Option<&str> {
        match self.0.get(name)? {
            ParameterValue::String(s) => Some(s),
            _ => None,
        }
    }

    /// A `string array` parameter.
    pub fn str_array(&self, name: &str) -> Option<&[String]> {
        match self.0.get(name)? {
            ParameterValue::StringArray(a) => Some(a),
            _ => None,
        }
    }

    /// A `double array` parameter.
    pub fn f64_array(&self, name: &str) -> Option<&[f64]> {
        match self.0.get(name)? {
            ParameterValue::DoubleArray(a) => Some(a),
            _ => None,
        }
    }

    /// All names and values, in name order.
    pub fn iter(&self) -> impl Iterator<Item = (&str, &ParameterValue)> {
        self.0.iter().map(|(n, v)| (n.as_str(), v))
    }
}

/// Application check over a whole proposed state: `values` is the state the set would leave,
/// `changed` the names it touches. `Err(reason)` refuses the set; the reason should name the
/// parameters involved.
pub type Validator = dyn Fn(&ParameterValues, &[&str]) -> Result<(), String> + Send;

/// Declared parameters and their values, enforcing the specs. No DDS.
pub struct ParameterStore {
    specs: BTreeMap<String, ParameterSpec>,
    values: ParameterValues,
    validator: Option<Box<Validator>>,
    /// Names whose value changed since the last [`take_changed`](Self::take_changed).
    changed: Vec<String>,
}

impl fmt::Debug for ParameterStore {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("ParameterStore")
            .field("values", &self.values)
            .field("validator", &self.validator.is_some())
            .finish()
    }
}

impl ParameterStore {
    /// A store holding each spec's default. Fails on a bad or duplicate spec.
    pub fn new(specs: impl IntoIterator<Item = ParameterSpec>) -> Result<Self, ParameterError> {
        let mut map = BTreeMap::new();
        let mut values = BTreeMap::new();
        for spec in specs {
            spec.validate().map_err(|reason| ParameterError::BadSpec {
                name: spec.name.clone(),
                reason,
            })?;
            if map.contains_key(&spec.name) {
                return Err(ParameterError::Duplicate { name: spec.name });
            }
            // `validate` passed, so `check` converts the default to the declared type.
            let default = spec
                .check(spec.default.clone())
                .unwrap_or(spec.default.clone());
            values.insert(spec.name.clone(), default);
            map.insert(spec.name.clone(), spec);
        }
        Ok(ParameterStore {
            specs: map,
            values: ParameterValues(values),
            validator: None,
            changed: Vec::new(),
        })
    }

    /// Installs the application validator, called on every set after the per-parameter checks.
    pub fn with_validator(
        mut self,
        validator: impl Fn(&ParameterValues, &[&str]) -> Result<(), String> + Send + 'static,
    ) -> Self {
        self.validator = Some(Box::new(validator));
        self
    }

    /// Applies start-up values (from `-p` and parameter files), read-only parameters included,
    /// then runs the validator once over the result. Returns the names that are not declared
    /// (ROS ignores those; the caller should warn). On error nothing is changed.
    pub fn apply_overrides(
        &mut self,
        overrides: impl IntoIterator<Item = (String, ParameterValue)>,
    ) -> Result<Vec<String>, ParameterError> {
        let mut proposed = self.values.clone();
        let mut unknown = Vec::new();
        let mut touched = Vec::new();
        for (name, value) in overrides {
            let Some(spec) = self.specs.get(&name) else {
                unknown.push(name);
                continue;
            };
            let value = spec
                .check(value)
                .map_err(|reason| ParameterError::BadOverride {
                    name: name.clone(),
                    reason,
                })?;
            proposed.0.insert(name.clone(), value);
            touched.push(name);
        }
        self.run_validator(&proposed, &touched)
            .map_err(|reason| ParameterError::Rejected { reason })?;
        self.values = proposed;
        Ok(unknown)
    }

    /// Current values.
    pub fn values(&self) -> &ParameterValues {
        &self.values
    }

    /// The value of `name`, if declared.
    pub fn get(&self, name: &str) -> Option<&ParameterValue> {
        self.values.get(name)
    }

    /// The spec of `name`, if declared.
    pub fn spec(&self, name: &str) -> Option<&ParameterSpec> {
        self.specs.get(name)
    }

    /// All specs, in name order.
    pub fn specs(&self) -> impl Iterator<Item = &ParameterSpec> {
        self.specs.values()
    }

    /// Sets one parameter as a service client would: refused if undeclared, read-only, of the
    /// wrong type, out of range, or refused by the validator. Returns the value stored if it
    /// changed, `None` if it was already that value.
    pub fn set(
        &mut self,
        name: &str,
        value: ParameterValue,
    ) -> Result<Option<ParameterValue>, String> {
        let mut changed = self.set_all(vec![(name.to_string(), value)])?;
        Ok(changed.pop().map(|(_, v)| v))
    }

    /// Sets several parameters all or nothing: if any is refused, none changes and the reason
    /// names the first refused one. Returns the parameters whose value changed.
    pub fn set_all(
        &mut self,
        params: Vec<(String, ParameterValue)>,
    ) -> Result<Vec<(String, ParameterValue)>, String> {
        let mut proposed = self.values.clone();
        let mut touched: Vec<String> = Vec::new();
        for (name, value) in params {
            let Some(spec) = self.specs.get(&name) else {
                return Err(format!("parameter '{name}' is not declared"));
            };
            if spec.read_only {
                return Err(format!(
                    "parameter '{name}' is read-only (set it at start-up with -p or a \
                     parameter file)"
                ));
            }
            let value = spec.check(value)?;
            proposed.0.insert(name.clone(), value);
            if !touched.contains(&name) {
                touched.push(name);
            }
        }
        self.run_validator(&proposed, &touched)?;
        let changed: Vec<(String, ParameterValue)> = touched
            .into_iter()
            .filter(|name| proposed.get(name) != self.values.get(name))
            .map(|name| {
                let value = proposed.0[&name].clone();
                (name, value)
            })
            .collect();
        for (name, _) in &changed {
            if !self.changed.contains(name) {
                self.changed.push(name.clone());
            }
        }
        self.values = proposed;
        Ok(changed)
    }

    /// Names whose value changed since the last call, in the order they first changed.
    pub fn take_changed(&mut self) -> Vec<String> {
        std::mem::take(&mut self.changed)
    }

    /// Answers `list_parameters` with rclcpp's semantics: with no prefixes, the names with
    /// fewer than `depth` dots (`depth` 0: all); otherwise the names equal to a prefix or
    /// under `prefix.` within `depth` more levels. `prefixes` in the answer are the distinct
    /// namespaces (up to the last dot) of the names listed.
    pub fn list(&self, prefixes: &[String], depth: u64) -> ListParametersResult {
        let within_depth = |s: &str| depth == 0 || (s.matches('.').count() as u64) < depth;
        let mut result = ListParametersResult {
            names: vec![],
            prefixes: vec![],
        };
        for name in self.specs.keys() {
            let listed = if prefixes.is_empty() {
                within_depth(name)
            } else {
                prefixes.iter().any(|prefix| {
                    name == prefix
                        || name
                            .strip_prefix(prefix.as_str())
                            .and_then(|rest| rest.strip_prefix('.'))
                            .is_some_and(|rest| within_depth(&format!(".{rest}")))
                })
            };
            if listed {
                result.names.push(name.clone());
                if let Some((namespace, _)) = name.rsplit_once('.') {
                    if !result.prefixes.iter().any(|p| p == namespace) {
                        result.prefixes.push(namespace.to_string());
                    }
                }
            }
        }
        result
    }

    fn run_validator(&self, proposed: &ParameterValues, touched: &[String]) -> Result<(), String> {
        match &self.validator {
            Some(validate) if !touched.is_empty() => {
                let names: Vec<&str> = touched.iter().map(String::as_str).collect();
                validate(proposed, &names)
            }
            _ => Ok(()),
        }
    }
}

/// `NodeOptions` for a node served by [`ParameterServer`]: ros2-client's own parameter
/// services are off (they would answer the same requests), rosout is on.
pub fn node_options() -> NodeOptions {
    NodeOptions::new()
        .start_parameter_services(false)
        .enable_rosout(true)
}

/// The six `rcl_interfaces` parameter services and `/parameter_events`, over a
/// [`ParameterStore`].
pub struct ParameterServer {
    store: ParameterStore,
    node_name: String,
    list: Server<ListParametersRequest, ListParametersResponse>,
    get: Server<GetParametersRequest, GetParametersResponse>,
    get_types: Server<GetParameterTypesRequest, GetParameterTypesResponse>,
    set: Server<SetParametersRequest, SetParametersResponse>,
    set_atomically: Server<SetParametersRequest, SetParametersAtomicallyResponse>,
    describe: Server<DescribeParametersRequest, DescribeParametersResponse>,
    events: Publisher<raw::ParameterEvent>,
    saturated: bool,
}

impl ParameterServer {
    /// Creates the services on `node` (made with [`node_options`]) and announces every
    /// parameter in one `/parameter_events` message, as rclcpp does on declaration. The
    /// services are named after the node, with no remaps.
    pub fn new(node: &mut Node, store: ParameterStore) -> Result<Self, ServiceSetupError> {
        let resolver = plain_resolver(node)?;
        Self::with_names(node, store, &resolver)
    }

    /// As [`new`](Self::new), with every service name (`~/get_parameters`, ...) and
    /// `/parameter_events` resolved by `resolver`: the node's name, namespace and `-r`
    /// rules, as rclcpp's parameter service names follow remaps.
    pub fn with_names(
        node: &mut Node,
        store: ParameterStore,
        resolver: &NameResolver,
    ) -> Result<Self, ServiceSetupError> {
        const PKG: &str = "rcl_interfaces";
        let events_name = resolver
            .resolve_topic("/parameter_events")
            .map_err(|e| e.to_string())
            .and_then(|n| names::absolute(&n).map_err(|e| e.to_string()))
            .map_err(|reason| ServiceSetupError::Name {
                node: resolver.fully_qualified_node_name(),
                service: "/parameter_events".to_string(),
                reason,
            })?;
        let topic = node.create_topic(
            &events_name,
            MessageTypeName::new(PKG, "ParameterEvent"),
            &qos::parameter_events(),
        )?;
        let server = ParameterServer {
            node_name: node.fully_qualified_name(),
            list: create_service(node, resolver, "~/list_parameters", PKG, "ListParameters")?,
            get: create_service(node, resolver, "~/get_parameters", PKG, "GetParameters")?,
            get_types: create_service(
                node,
                resolver,
                "~/get_parameter_types",
                PKG,
                "GetParameterTypes",
            )?,
            set: create_service(node, resolver, "~/set_parameters", PKG, "SetParameters")?,
            set_atomically: create_service(
                node,
                resolver,
                "~/set_parameters_atomically",
                PKG,
                "SetParametersAtomically",
            )?,
            describe: create_service(
                node,
                resolver,
                "~/describe_parameters",
                PKG,
                "DescribeParameters",
            )?,
            events: node.create_publisher(&topic, Some(qos::parameter_events()))?,
            store,
            saturated: false,
        };
        let declared: Vec<(String, ParameterValue)> = server
            .store
            .values()
            .iter()
            .map(|(n, v)| (n.to_string(), v.clone()))
            .collect();
        server.publish_event(declared, Vec::new());
        Ok(server)
    }

    /// Answers every pending request (up to a bound per service) without blocking, publishes
    /// a `/parameter_events` message per accepted change, and returns the names whose value
    /// changed since the last poll, from the services or from [`set`](Self::set).
    pub fn poll(&mut self) -> Vec<String> {
        let reads = self.serve_reads();
        let sets = self.serve_sets();
        self.saturated = reads || sets;
        self.store.take_changed()
    }

    /// Registers the six services with `registry`: a request arriving makes its poll return.
    pub fn register(&mut self, registry: &rustdds::mio1::Registry) -> std::io::Result<()> {
        use super::services::register;
        register(&mut self.list, registry)?;
        register(&mut self.get, registry)?;
        register(&mut self.get_types, registry)?;
        register(&mut self.set, registry)?;
        register(&mut self.set_atomically, registry)?;
        register(&mut self.describe, registry)
    }

    /// Whether the last [`poll`](Self::poll) stopped at a service's bound, so requests may
    /// still be waiting (their wake-up was consumed by the first take).
    pub fn saturated(&self) -> bool {
        self.saturated
    }

    /// Current values.
    pub fn values(&self) -> &ParameterValues {
        self.store.values()
    }

    /// The store (specs and values).
    pub fn store(&self) -> &ParameterStore {
        &self.store
    }

    /// Sets parameters from the application itself, with the same checks as a remote atomic
    /// set (read-only ones are refused too), and publishes the event. The names also come
    /// back from the next [`poll`](Self::poll).
    pub fn set(&mut self, params: Vec<(String, ParameterValue)>) -> Result<(), String> {
        let changed = self.store.set_all(params)?;
        self.publish_event(Vec::new(), changed);
        Ok(())
    }

    /// Answers the read services; true when one stopped at its bound.
    fn serve_reads(&mut self) -> bool {
        let store = &self.store;
        let list = serve(&self.list, |req| ListParametersResponse {
            result: store.list(&req.prefixes, req.depth),
        });
        let get = serve(&self.get, |req| GetParametersResponse {
            values: req
                .names
                .iter()
                .map(|n| ParameterValue::to_wire(store.get(n)))
                .collect(),
        });
        let types = serve(&self.get_types, |req| GetParameterTypesResponse {
            values: req
                .names
                .iter()
                .map(|n| store.get(n).map_or(PARAMETER_NOT_SET, |v| v.kind().code()))
                .collect(),
        });
        let describe = serve(&self.describe, |req| DescribeParametersResponse {
            values: req
                .names
                .iter()
                .map(|n| match store.spec(n) {
                    Some(spec) => spec.descriptor(),
                    None => unknown_descriptor(n),
                })
                .collect(),
        });
        [list, get, types, describe].contains(&MAX_REQUESTS_PER_POLL)
    }

    /// Answers the set services; true when one stopped at its bound.
    fn serve_sets(&mut self) -> bool {
        let mut changed_all = Vec::new();
        let store = &mut self.store;
        let set = serve(&self.set, |req| SetParametersResponse {
            // Each parameter on its own, as rclcpp's set_parameters does.
            results: req
                .parameter
                .into_iter()
                .map(|p| {
                    let result = decode(p).and_then(|p| store.set_all(vec![p]));
                    set_result(result.map(|changed| changed_all.extend(changed)))
                })
                .collect(),
        });
        let atomically = serve(&self.set_atomically, |req| {
            let params: Result<Vec<_>, String> = req.parameter.into_iter().map(decode).collect();
            let result = params.and_then(|p| store.set_all(p));
            SetParametersAtomicallyResponse {
                result: set_result(result.map(|changed| changed_all.extend(changed))),
            }
        });
        if !changed_all.is_empty() {
            self.publish_event(Vec::new(), changed_all);
        }
        [set, atomically].contains(&MAX_REQUESTS_PER_POLL)
    }

    fn publish_event(
        &self,
        new: Vec<(String, ParameterValue)>,
        changed: Vec<(String, ParameterValue)>,
    ) {
        if new.is_empty() && changed.is_empty() {
            return;
        }
        let wire = |params: Vec<(String, ParameterValue)>| -> Vec<raw::Parameter> {
            params
                .into_iter()
                .map(|(name, value)| raw::Parameter {
                    name,
                    value: ParameterValue::to_wire(Some(&value)),
                })
                .collect()
        };
        let event = raw::ParameterEvent {
            stamp: builtin_interfaces::Time::now(),
            node: self.node_name.clone(),
            new_parameters: wire(new),
            changed_parameters: wire(changed),
            deleted_parameters: Vec::new(),
        };
        if let Err(e) = self.events.publish(event) {
            warn!(
                "{}: cannot publish /parameter_events: {e:?}",
                self.node_name
            );
        }
    }
}

fn decode(p: raw::Parameter) -> Result<(String, ParameterValue), String> {
    match ParameterValue::from_wire(p.value) {
        Ok(Some(value)) => Ok((p.name, value)),
        Ok(None) => Err(format!(
            "parameter '{}' cannot be unset: declared parameters always have a value",
            p.name
        )),
        Err(code) => Err(format!(
            "parameter '{}': unknown parameter type code {code}",
            p.name
        )),
    }
}

fn set_result(result: Result<(), String>) -> raw::SetParametersResult {
    match result {
        Ok(()) => raw::SetParametersResult {
            successful: true,
            reason: String::new(),
        },
        Err(reason) => raw::SetParametersResult {
            successful: false,
            reason,
        },
    }
}

fn unknown_descriptor(name: &str) -> raw::ParameterDescriptor {
    raw::ParameterDescriptor {
        name: name.to_string(),
        r#type: PARAMETER_NOT_SET,
        description: String::new(),
        additional_constraints: String::new(),
        read_only: false,
        dynamic_typing: false,
        floating_point_range: vec![],
        integer_range: vec![],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn specs() -> Vec<ParameterSpec> {
        vec![
            ParameterSpec::new("sim.rate_hz", 60.0, "Frames per second [Hz]")
                .float_range(1.0, 240.0, 0.0),
            ParameterSpec::new("sim.substeps", 8, "Substeps per frame").integer_range(1, 64, 1),
            ParameterSpec::new("garment.rows", 32_i64, "Rows").integer_range(4, 128, 4),
            ParameterSpec::new("integrator", "fb_euler", "Integrator")
                .choices(&["fb_euler", "euler", "rk4"]),
            ParameterSpec::new("skeleton.fixed_frame", "world", "Fixed frame").read_only(),
            ParameterSpec::new("paused", false, "Paused"),
        ]
    }

    fn store() -> ParameterStore {
        ParameterStore::new(specs()).unwrap()
    }

    #[test]
    fn an_empty_array_takes_the_declared_array_type() {
        let gravity = ParameterSpec::new("sim.gravity", vec![0.0, 0.0, -9.81], "Gravity");
        let empty = ParameterValue::from_yaml_str("[]").unwrap();
        assert_eq!(
            gravity.check(empty.clone()),
            Ok(ParameterValue::DoubleArray(vec![]))
        );
        // Only an array parameter takes it.
        let rate = ParameterSpec::new("sim.rate_hz", 60.0, "Rate");
        assert!(rate.check(empty).is_err());
    }

    #[test]
    fn defaults_are_stored() {
        let s = store();
        assert_eq!(s.values().f64("sim.rate_hz"), Some(60.0));
        assert_eq!(s.values().i64("sim.substeps"), Some(8));
        assert_eq!(s.values().str("integrator"), Some("fb_euler"));
        assert_eq!(s.values().bool("paused"), Some(false));
    }

    #[test]
    fn out_of_range_is_refused_with_the_range_and_changes_nothing() {
        let mut s = store();
        let reason = s.set("sim.rate_hz", 1000.0.into()).unwrap_err();
        assert!(reason.contains("'sim.rate_hz'"), "{reason}");
        assert!(reason.contains("[1, 240]"), "{reason}");
        assert_eq!(s.values().f64("sim.rate_hz"), Some(60.0));
        assert!(s.set("sim.rate_hz", f64::NAN.into()).is_err());
        assert_eq!(s.set("sim.rate_hz", 30.0.into()), Ok(Some(30.0.into())));
        assert_eq!(s.take_changed(), ["sim.rate_hz"]);
    }

    #[test]
    fn integer_steps_are_enforced() {
        let mut s = store();
        let reason = s.set("garment.rows", 30_i64.into()).unwrap_err();
        assert!(reason.contains("[4, 128] in steps of 4"), "{reason}");
        assert!(s.set("garment.rows", 36_i64.into()).is_ok());
        assert!(s.set("garment.rows", 128_i64.into()).is_ok());
        assert!(s.set("garment.rows", 0_i64.into()).is_err());
    }

    #[test]
    fn float_steps_allow_rounding() {
        let r = FloatRange {
            from: 0.0,
            to: 1.0,
            step: 0.1,
        };
        assert!(r.contains(0.3)); // 0.30000000000000004 / 0.1 is not exactly 3
        assert!(!r.contains(0.35));
        assert!(r.contains(1.0));
    }

    #[test]
    fn wrong_type_unknown_and_read_only_are_refused() {
        let mut s = store();
        let reason = s.set("sim.rate_hz", "fast".into()).unwrap_err();
        assert!(reason.contains("is of type double"), "{reason}");
        let reason = s.set("no.such", 1_i64.into()).unwrap_err();
        assert!(reason.contains("'no.such' is not declared"), "{reason}");
        let reason = s.set("skeleton.fixed_frame", "map".into()).unwrap_err();
        assert!(reason.contains("read-only"), "{reason}");
        let reason = s.set("integrator", "verlet".into()).unwrap_err();
        assert!(reason.contains("one of: fb_euler, euler, rk4"), "{reason}");
        assert_eq!(s.values().str("integrator"), Some("fb_euler"));
    }

    #[test]
    fn integer_is_accepted_for_a_double() {
        let mut s = store();
        assert_eq!(s.set("sim.rate_hz", 30_i64.into()), Ok(Some(30.0.into())));
        assert_eq!(s.get("sim.rate_hz"), Some(&ParameterValue::Double(30.0)));
        // Not the other way round: a double for an integer would lose its fraction.
        assert!(s.set("sim.substeps", 4.0.into()).is_err());
    }

    #[test]
    fn atomic_set_is_all_or_nothing() {
        let mut s = store();
        let bad = vec![
            ("sim.rate_hz".to_string(), 30.0.into()),
            ("sim.substeps".to_string(), 1000_i64.into()),
        ];
        let reason = s.set_all(bad).unwrap_err();
        assert!(reason.contains("'sim.substeps'"), "{reason}");
        assert_eq!(s.values().f64("sim.rate_hz"), Some(60.0));
        assert!(s.take_changed().is_empty());
    }

    #[test]
    fn unchanged_value_is_not_reported() {
        let mut s = store();
        assert_eq!(s.set("sim.rate_hz", 60.0.into()), Ok(None));
        assert!(s.take_changed().is_empty());
    }

    #[test]
    fn validator_sees_the_proposed_state() {
        // Cross-parameter rule: at most 1920 substeps per second.
        let mut s = store().with_validator(|values, _changed| {
            let rate = values.f64("sim.rate_hz").unwrap_or(0.0);
            let substeps = values.i64("sim.substeps").unwrap_or(0) as f64;
            if rate * substeps > 1920.0 {
                Err(format!(
                    "sim.rate_hz * sim.substeps = {} exceeds 1920",
                    rate * substeps
                ))
            } else {
                Ok(())
            }
        });
        assert!(s.set("sim.substeps", 32_i64.into()).is_ok()); // 60 * 32 = 1920
        let reason = s.set("sim.rate_hz", 120.0.into()).unwrap_err();
        assert!(reason.contains("exceeds 1920"), "{reason}");
        assert_eq!(s.values().f64("sim.rate_hz"), Some(60.0));
        // Both at once pass, as the validator sees the final state.
        let both = vec![
            ("sim.rate_hz".to_string(), 120.0.into()),
            ("sim.substeps".to_string(), 16_i64.into()),
        ];
        assert!(s.set_all(both).is_ok());
    }

    #[test]
    fn overrides_set_read_only_values_and_report_unknown_names() {
        let mut s = store();
        let unknown = s
            .apply_overrides([
                ("skeleton.fixed_frame".to_string(), "map".into()),
                ("typo".to_string(), 1_i64.into()),
            ])
            .unwrap();
        assert_eq!(unknown, ["typo"]);
        assert_eq!(s.values().str("skeleton.fixed_frame"), Some("map"));
        let err = s
            .apply_overrides([("sim.rate_hz".to_string(), 0.5.into())])
            .unwrap_err();
        assert!(err.to_string().contains("'sim.rate_hz'"), "{err}");
    }

    #[test]
    fn bad_specs_are_errors() {
        let out_of_own_range = ParameterSpec::new("a", 500.0, "").float_range(1.0, 240.0, 0.0);
        assert!(matches!(
            ParameterStore::new([out_of_own_range]),
            Err(ParameterError::BadSpec { .. })
        ));
        let wrong_range_kind = ParameterSpec::new("a", 1.0, "").integer_range(0, 2, 1);
        assert!(ParameterStore::new([wrong_range_kind]).is_err());
        assert!(ParameterStore::new([ParameterSpec::new("1a", 1.0, "")]).is_err());
        assert!(ParameterStore::new([ParameterSpec::new("a..b", 1.0, "")]).is_err());
        let twice = [
            ParameterSpec::new("a", 1.0, ""),
            ParameterSpec::new("a", 2.0, ""),
        ];
        assert!(matches!(
            ParameterStore::new(twice),
            Err(ParameterError::Duplicate { .. })
        ));
    }

    #[test]
    fn descriptor_carries_ranges_and_choices() {
        let s = store();
        let d = s.spec("sim.rate_hz").unwrap().descriptor();
        assert_eq!(d.r#type, 3);
        assert_eq!(d.floating_point_range.len(), 1);
        assert_eq!(d.floating_point_range[0].to_value, 240.0);
        assert!(d.integer_range.is_empty());
        let d = s.spec("garment.rows").unwrap().descriptor();
        assert_eq!(d.integer_range[0].step, 4);
        let d = s.spec("integrator").unwrap().descriptor();
        assert!(d.additional_constraints.contains("rk4"));
        assert!(
            s.spec("skeleton.fixed_frame")
                .unwrap()
                .descriptor()
                .read_only
        );
    }

    #[test]
    fn list_matches_rclcpp() {
        let s = ParameterStore::new(
            ["a", "a.b", "a.b.c", "ab", "x.y"]
                .iter()
                .map(|n| ParameterSpec::new(*n, 0_i64, "")),
        )
        .unwrap();
        let list = |prefixes: &[&str], depth| {
            let prefixes: Vec<String> = prefixes.iter().map(|p| p.to_string()).collect();
            s.list(&prefixes, depth)
        };
        let all = list(&[], 0);
        assert_eq!(all.names, ["a", "a.b", "a.b.c", "ab", "x.y"]);
        assert_eq!(all.prefixes, ["a", "a.b", "x"]);
        assert_eq!(list(&[], 1).names, ["a", "ab"]);
        assert_eq!(list(&["a"], 0).names, ["a", "a.b", "a.b.c"]);
        assert_eq!(list(&["a"], 1).names, ["a"]);
        assert_eq!(list(&["a"], 2).names, ["a", "a.b"]);
    }

    #[test]
    fn unset_and_unknown_wire_types_are_refused() {
        let unset = raw::Parameter {
            name: "sim.rate_hz".into(),
            value: ParameterValue::to_wire(None),
        };
        let reason = decode(unset).unwrap_err();
        assert!(reason.contains("'sim.rate_hz' cannot be unset"), "{reason}");
        let mut value = ParameterValue::to_wire(Some(&ParameterValue::Integer(1)));
        value.ptype = 42;
        let reason = decode(raw::Parameter {
            name: "x".into(),
            value,
        })
        .unwrap_err();
        assert!(
            reason.contains("unknown parameter type code 42"),
            "{reason}"
        );
        assert!(!set_result(Err("no".into())).successful);
    }

    #[test]
    fn wire_round_trip() {
        let values = [
            ParameterValue::Bool(true),
            ParameterValue::Integer(-3),
            ParameterValue::Double(0.25),
            ParameterValue::String("rk4".into()),
            ParameterValue::ByteArray(vec![1, 2]),
            ParameterValue::BoolArray(vec![true]),
            ParameterValue::IntegerArray(vec![4]),
            ParameterValue::DoubleArray(vec![0.5]),
            ParameterValue::StringArray(vec!["a".into()]),
        ];
        for v in values {
            let wire = ParameterValue::to_wire(Some(&v));
            assert_eq!(wire.ptype, v.kind().code());
            assert_eq!(ParameterValue::from_wire(wire), Ok(Some(v)));
        }
        assert_eq!(
            ParameterValue::from_wire(ParameterValue::to_wire(None)),
            Ok(None)
        );
    }
}
