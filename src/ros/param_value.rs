//! The typed value of a ROS parameter, as the command line and parameter files give it.
//!
//! Typing follows rcl's YAML rules: `1` is an integer, `1.0` (or `1e3`, `.inf`) a double,
//! `true`/`false` a bool, anything else (or anything quoted) a string, and a flow or block
//! sequence of one of those an array of it. Arrays must be homogeneous, as in rcl, and
//! nested arrays or maps are not values. One difference: YAML 1.1 spellings `yes`/`no`/`on`/
//! `off`, which rcl also reads as bools, stay strings here (the YAML parser follows 1.2).

use std::fmt;

use serde_norway::Value;

/// A parameter value (ROS 2 `rcl_interfaces/msg/ParameterValue`, without NOT_SET).
#[derive(Clone, Debug, PartialEq)]
pub enum ParameterValue {
    /// `bool`.
    Bool(bool),
    /// `integer` (int64).
    Integer(i64),
    /// `double` (float64).
    Double(f64),
    /// `string`.
    String(String),
    /// `byte_array` (never produced by YAML; kept for services).
    ByteArray(Vec<u8>),
    /// `bool_array`.
    BoolArray(Vec<bool>),
    /// `integer_array`.
    IntegerArray(Vec<i64>),
    /// `double_array`.
    DoubleArray(Vec<f64>),
    /// `string_array`.
    StringArray(Vec<String>),
}

/// A YAML value that is not a ROS parameter value.
#[derive(Debug, Clone, thiserror::Error, PartialEq, Eq)]
pub enum ValueError {
    /// The text is not YAML.
    #[error("not valid YAML: {0}")]
    Yaml(String),
    /// `~`, `null` or nothing.
    #[error("no value (null)")]
    Null,
    /// An array mixing element types.
    #[error("array mixes {first} and {other} elements (arrays must be homogeneous)")]
    MixedArray {
        /// Type of the first element.
        first: &'static str,
        /// Type of the offending element.
        other: &'static str,
    },
    /// An array inside an array, or a map where a value was expected.
    #[error("{0} is not a parameter value")]
    Unsupported(&'static str),
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum Scalar {
    Bool,
    Integer,
    Double,
    String,
}

impl Scalar {
    fn name(self) -> &'static str {
        match self {
            Scalar::Bool => "bool",
            Scalar::Integer => "integer",
            Scalar::Double => "double",
            Scalar::String => "string",
        }
    }
}

/// Types one YAML scalar; `None` for non-scalars.
fn scalar(v: &Value) -> Result<ParameterValue, ValueError> {
    match v {
        Value::Null => Err(ValueError::Null),
        Value::Bool(b) => Ok(ParameterValue::Bool(*b)),
        Value::Number(n) => {
            if let Some(i) = n.as_i64() {
                Ok(ParameterValue::Integer(i))
            } else {
                // A float, or an integer beyond int64 (rcl falls back to strtod too).
                Ok(ParameterValue::Double(n.as_f64().unwrap_or(f64::NAN)))
            }
        }
        Value::String(s) => Ok(ParameterValue::String(s.clone())),
        Value::Sequence(_) => Err(ValueError::Unsupported("a nested array")),
        Value::Mapping(_) => Err(ValueError::Unsupported("a map")),
        Value::Tagged(t) => scalar(&t.value),
    }
}

impl ParameterValue {
    /// True for an array of any type with no element.
    pub fn is_empty_array(&self) -> bool {
        match self {
            ParameterValue::ByteArray(a) => a.is_empty(),
            ParameterValue::BoolArray(a) => a.is_empty(),
            ParameterValue::IntegerArray(a) => a.is_empty(),
            ParameterValue::DoubleArray(a) => a.is_empty(),
            ParameterValue::StringArray(a) => a.is_empty(),
            _ => false,
        }
    }

    /// Types a parsed YAML node as rcl does.
    pub fn from_yaml(v: &Value) -> Result<Self, ValueError> {
        let Value::Sequence(items) = v else {
            return scalar(v);
        };
        // `[]` (what `ros2 param dump` writes for an empty array) has no element type; it is
        // typed as an empty string array here and takes the declared array type when set
        // (`ParamSpec::check`).
        let Some(first) = items.first() else {
            return Ok(ParameterValue::StringArray(Vec::new()));
        };
        let values = items.iter().map(scalar).collect::<Result<Vec<_>, _>>()?;
        let kind = |p: &ParameterValue| match p {
            ParameterValue::Bool(_) => Scalar::Bool,
            ParameterValue::Integer(_) => Scalar::Integer,
            ParameterValue::Double(_) => Scalar::Double,
            _ => Scalar::String,
        };
        let first_kind = kind(&scalar(first)?);
        if let Some(other) = values.iter().map(kind).find(|k| *k != first_kind) {
            return Err(ValueError::MixedArray {
                first: first_kind.name(),
                other: other.name(),
            });
        }
        macro_rules! collect {
            ($variant:ident, $array:ident) => {
                ParameterValue::$array(
                    values
                        .into_iter()
                        .filter_map(|v| match v {
                            ParameterValue::$variant(x) => Some(x),
                            _ => None,
                        })
                        .collect(),
                )
            };
        }
        Ok(match first_kind {
            Scalar::Bool => collect!(Bool, BoolArray),
            Scalar::Integer => collect!(Integer, IntegerArray),
            Scalar::Double => collect!(Double, DoubleArray),
            Scalar::String => collect!(String, StringArray),
        })
    }

    /// Parses and types the text of a `-p name:=value` value.
    pub fn from_yaml_str(text: &str) -> Result<Self, ValueError> {
        let v: Value = serde_norway::from_str(text).map_err(|e| ValueError::Yaml(e.to_string()))?;
        Self::from_yaml(&v)
    }

    /// The ROS type name (`bool`, `integer`, `double_array`, ...), for messages.
    pub fn type_name(&self) -> &'static str {
        match self {
            ParameterValue::Bool(_) => "bool",
            ParameterValue::Integer(_) => "integer",
            ParameterValue::Double(_) => "double",
            ParameterValue::String(_) => "string",
            ParameterValue::ByteArray(_) => "byte_array",
            ParameterValue::BoolArray(_) => "bool_array",
            ParameterValue::IntegerArray(_) => "integer_array",
            ParameterValue::DoubleArray(_) => "double_array",
            ParameterValue::StringArray(_) => "string_array",
        }
    }

    /// The value as a double; integers convert too (ROS users write `2` for `2.0`).
    pub fn as_f64(&self) -> Option<f64> {
        match self {
            ParameterValue::Double(d) => Some(*d),
            ParameterValue::Integer(i) => Some(*i as f64),
            _ => None,
        }
    }

    /// The value as an integer (integers only).
    pub fn as_i64(&self) -> Option<i64> {
        match self {
            ParameterValue::Integer(i) => Some(*i),
            _ => None,
        }
    }

    /// The value as a bool.
    pub fn as_bool(&self) -> Option<bool> {
        match self {
            ParameterValue::Bool(b) => Some(*b),
            _ => None,
        }
    }

    /// The value as a string.
    pub fn as_str(&self) -> Option<&str> {
        match self {
            ParameterValue::String(s) => Some(s),
            _ => None,
        }
    }
}

impl fmt::Display for ParameterValue {
    /// YAML-like text, as `ros2 param get` shows values.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fn list<T: fmt::Debug>(f: &mut fmt::Formatter<'_>, items: &[T]) -> fmt::Result {
            write!(f, "[")?;
            for (i, x) in items.iter().enumerate() {
                if i > 0 {
                    write!(f, ", ")?;
                }
                write!(f, "{x:?}")?;
            }
            write!(f, "]")
        }
        match self {
            ParameterValue::Bool(b) => write!(f, "{b}"),
            ParameterValue::Integer(i) => write!(f, "{i}"),
            ParameterValue::Double(d) => write!(f, "{d:?}"),
            ParameterValue::String(s) => write!(f, "{s}"),
            ParameterValue::ByteArray(v) => list(f, v),
            ParameterValue::BoolArray(v) => list(f, v),
            ParameterValue::IntegerArray(v) => list(f, v),
            ParameterValue::DoubleArray(v) => list(f, v),
            ParameterValue::StringArray(v) => list(f, v),
        }
    }
}

impl From<ParameterValue> for ros2_client::ParameterValue {
    fn from(v: ParameterValue) -> Self {
        use ros2_client::ParameterValue as R;
        match v {
            ParameterValue::Bool(b) => R::Boolean(b),
            ParameterValue::Integer(i) => R::Integer(i),
            ParameterValue::Double(d) => R::Double(d),
            ParameterValue::String(s) => R::String(s),
            ParameterValue::ByteArray(a) => R::ByteArray(a),
            ParameterValue::BoolArray(a) => R::BooleanArray(a),
            ParameterValue::IntegerArray(a) => R::IntegerArray(a),
            ParameterValue::DoubleArray(a) => R::DoubleArray(a),
            ParameterValue::StringArray(a) => R::StringArray(a),
        }
    }
}

/// ros2-client's value was NOT_SET, which has no counterpart here.
#[derive(Debug, Clone, Copy, thiserror::Error, PartialEq, Eq)]
#[error("parameter value is NOT_SET")]
pub struct NotSet;

impl TryFrom<ros2_client::ParameterValue> for ParameterValue {
    type Error = NotSet;
    fn try_from(v: ros2_client::ParameterValue) -> Result<Self, NotSet> {
        use ros2_client::ParameterValue as R;
        Ok(match v {
            R::NotSet => return Err(NotSet),
            R::Boolean(b) => ParameterValue::Bool(b),
            R::Integer(i) => ParameterValue::Integer(i),
            R::Double(d) => ParameterValue::Double(d),
            R::String(s) => ParameterValue::String(s),
            R::ByteArray(a) => ParameterValue::ByteArray(a),
            R::BooleanArray(a) => ParameterValue::BoolArray(a),
            R::IntegerArray(a) => ParameterValue::IntegerArray(a),
            R::DoubleArray(a) => ParameterValue::DoubleArray(a),
            R::StringArray(a) => ParameterValue::StringArray(a),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::ParameterValue as P;
    use super::*;

    #[test]
    fn scalars_are_typed_like_rcl() {
        assert_eq!(P::from_yaml_str("1"), Ok(P::Integer(1)));
        assert_eq!(P::from_yaml_str("-7"), Ok(P::Integer(-7)));
        assert_eq!(P::from_yaml_str("1.0"), Ok(P::Double(1.0)));
        assert_eq!(P::from_yaml_str("1e3"), Ok(P::Double(1000.0)));
        assert_eq!(P::from_yaml_str("true"), Ok(P::Bool(true)));
        assert_eq!(P::from_yaml_str("False"), Ok(P::Bool(false)));
        assert_eq!(P::from_yaml_str("rk4"), Ok(P::String("rk4".into())));
        assert_eq!(P::from_yaml_str("'1'"), Ok(P::String("1".into())));
        assert_eq!(P::from_yaml_str("\"true\""), Ok(P::String("true".into())));
        assert_eq!(P::from_yaml_str(".inf"), Ok(P::Double(f64::INFINITY)));
        // Beyond int64, rcl falls back to a double.
        assert_eq!(
            P::from_yaml_str("9223372036854775808"),
            Ok(P::Double(9223372036854775808.0))
        );
    }

    #[test]
    fn arrays_are_homogeneous() {
        assert_eq!(P::from_yaml_str("[1, 2]"), Ok(P::IntegerArray(vec![1, 2])));
        assert_eq!(
            P::from_yaml_str("[1.0, 2.5]"),
            Ok(P::DoubleArray(vec![1.0, 2.5]))
        );
        assert_eq!(
            P::from_yaml_str("[a, 'b']"),
            Ok(P::StringArray(vec!["a".into(), "b".into()]))
        );
        assert_eq!(
            P::from_yaml_str("[true, false]"),
            Ok(P::BoolArray(vec![true, false]))
        );
        assert_eq!(
            P::from_yaml_str("[1, 2.0]"),
            Err(ValueError::MixedArray {
                first: "integer",
                other: "double"
            })
        );
        assert_eq!(P::from_yaml_str("[]"), Ok(P::StringArray(vec![])));
        assert_eq!(
            P::from_yaml_str("[[1]]"),
            Err(ValueError::Unsupported("a nested array"))
        );
        assert_eq!(
            P::from_yaml_str("{a: 1}"),
            Err(ValueError::Unsupported("a map"))
        );
        assert_eq!(P::from_yaml_str(""), Err(ValueError::Null));
        assert!(matches!(P::from_yaml_str("[1, "), Err(ValueError::Yaml(_))));
    }

    #[test]
    fn converts_to_and_from_ros2_client() {
        for v in [
            P::Bool(true),
            P::Integer(3),
            P::Double(0.5),
            P::String("x".into()),
            P::ByteArray(vec![1]),
            P::BoolArray(vec![false]),
            P::IntegerArray(vec![4]),
            P::DoubleArray(vec![1.5]),
            P::StringArray(vec!["s".into()]),
        ] {
            let r: ros2_client::ParameterValue = v.clone().into();
            assert_eq!(P::try_from(r), Ok(v));
        }
        assert_eq!(
            P::try_from(ros2_client::ParameterValue::NotSet),
            Err(NotSet)
        );
    }

    #[test]
    fn integers_read_as_doubles_but_not_the_reverse() {
        assert_eq!(P::Integer(2).as_f64(), Some(2.0));
        assert_eq!(P::Double(2.0).as_i64(), None);
        assert_eq!(P::DoubleArray(vec![1.0]).to_string(), "[1.0]");
        assert_eq!(P::Double(2.0).to_string(), "2.0");
    }
}
