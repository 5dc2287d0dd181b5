//! Argument checks shared by the functions. Every message names the function, the argument
//! (position and meaning) and what was expected.

use datafusion::arrow::datatypes::DataType;
use datafusion::common::{Result, ScalarValue, plan_err};
use datafusion::logical_expr::ColumnarValue;

/// A function's name and the meanings of its arguments, in order.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Params {
    pub(crate) name: &'static str,
    pub(crate) args: &'static [&'static str],
}

impl Params {
    /// "argument 5 (a1, degrees)".
    fn label(&self, i: usize) -> String {
        format!("argument {} ({})", i + 1, self.args[i])
    }

    pub(crate) fn check_count(&self, got: usize) -> Result<()> {
        if got != self.args.len() {
            return plan_err!(
                "{} takes {} arguments ({}), got {got}",
                self.name,
                self.args.len(),
                self.args.join(", ")
            );
        }
        Ok(())
    }

    /// Numbers of any width (and an untyped NULL) are accepted; strings, dates and the
    /// like are not, rather than being cast to a float that means nothing.
    pub(crate) fn check_number_type(&self, i: usize, t: &DataType) -> Result<()> {
        if t.is_numeric() || *t == DataType::Null {
            Ok(())
        } else {
            plan_err!("{}: {} must be a number, found {t}", self.name, self.label(i))
        }
    }

    pub(crate) fn check_string_type(&self, i: usize, t: &DataType) -> Result<()> {
        match t {
            DataType::Utf8 | DataType::LargeUtf8 | DataType::Utf8View => Ok(()),
            _ => plan_err!(
                "{}: {} must be a string literal such as 'ZYX', found {t}",
                self.name,
                self.label(i)
            ),
        }
    }

    /// The value of a literal number argument. `None` (a column or an expression) is the
    /// planning error the functions document.
    pub(crate) fn literal_number(&self, i: usize, v: Option<&ScalarValue>) -> Result<f64> {
        let Some(v) = v else {
            return plan_err!(
                "{}: {} must be a literal number (a constant in the query), not a column or \
                 an expression",
                self.name,
                self.label(i)
            );
        };
        if v.is_null() {
            return plan_err!("{}: {} must be a number, not NULL", self.name, self.label(i));
        }
        match v.cast_to(&DataType::Float64) {
            Ok(ScalarValue::Float64(Some(f))) => Ok(f),
            _ => plan_err!(
                "{}: {} must be a number, found {}",
                self.name,
                self.label(i),
                v.data_type()
            ),
        }
    }

    /// The value of a literal string argument.
    pub(crate) fn literal_string<'a>(
        &self,
        i: usize,
        v: Option<&'a ScalarValue>,
    ) -> Result<&'a str> {
        match v {
            Some(
                ScalarValue::Utf8(Some(s))
                | ScalarValue::LargeUtf8(Some(s))
                | ScalarValue::Utf8View(Some(s)),
            ) => Ok(s),
            Some(v) if v.is_null() => {
                plan_err!(
                    "{}: {} must be a string such as 'ZYX', not NULL",
                    self.name,
                    self.label(i)
                )
            }
            Some(v) => plan_err!(
                "{}: {} must be a string such as 'ZYX', found {}",
                self.name,
                self.label(i),
                v.data_type()
            ),
            None => plan_err!(
                "{}: {} must be a literal string such as 'ZYX' (a constant in the query), not a \
                 column or an expression",
                self.name,
                self.label(i)
            ),
        }
    }

    /// Turns a library error about the arguments (`what`) into a planning error.
    pub(crate) fn library_error(
        &self,
        what: &str,
        e: rotbatch::Error,
    ) -> datafusion::common::DataFusionError {
        datafusion::common::DataFusionError::Plan(format!("{}: {what}: {e}", self.name))
    }
}

/// The constant behind an evaluated argument, if it is one.
pub(crate) fn scalar(v: &ColumnarValue) -> Option<&ScalarValue> {
    match v {
        ColumnarValue::Scalar(s) => Some(s),
        ColumnarValue::Array(_) => None,
    }
}
