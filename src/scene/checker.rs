//! The checks every value of a scene file goes through on its way into a
//! validated scene (finite, non-negative, unit directions, cone angles,
//! ranges), each error naming the file and the JSON path of the value.

use glam::DVec3;

use crate::error::{Error, Result};

/// Checks a scene file's values, its errors naming the file and the
/// JSON path.
pub(super) struct Checker<'a> {
    pub(super) label: &'a str,
}

impl Checker<'_> {
    pub(super) fn err(&self, place: impl Into<String>, message: impl Into<String>) -> Error {
        Error::input(self.label, place, message)
    }

    pub(super) fn finite(&self, place: &str, x: f64) -> Result<f64> {
        if x.is_finite() {
            Ok(x)
        } else {
            Err(self.err(place, format!("expected a finite number, got {x}")))
        }
    }

    pub(super) fn vec3(&self, place: &str, v: [f64; 3]) -> Result<DVec3> {
        for (i, x) in v.iter().enumerate() {
            self.finite(&format!("{place}[{i}]"), *x)?;
        }
        Ok(DVec3::from_array(v))
    }

    pub(super) fn non_negative(&self, place: &str, x: f64) -> Result<f64> {
        let x = self.finite(place, x)?;
        if x < 0.0 {
            return Err(self.err(place, format!("expected a number ≥ 0, got {x}")));
        }
        Ok(x)
    }

    pub(super) fn color(&self, place: &str, v: [f64; 3]) -> Result<DVec3> {
        for (i, x) in v.iter().enumerate() {
            let at = format!("{place}[{i}]");
            self.finite(&at, *x)?;
            if *x < 0.0 {
                return Err(self.err(at, format!("colours must not be negative, got {x}")));
            }
        }
        Ok(DVec3::from_array(v))
    }

    pub(super) fn direction(&self, place: &str, v: [f64; 3]) -> Result<DVec3> {
        let d = self.vec3(place, v)?;
        let len = d.length();
        // Written so that NaN fails too.
        #[allow(clippy::neg_cmp_op_on_partial_ord)]
        if !(len > 1e-12) || !len.is_finite() {
            return Err(self.err(place, "a direction must not be zero-length"));
        }
        Ok(d / len)
    }

    pub(super) fn cone_angle(&self, place: &str, x: f64) -> Result<f64> {
        let x = self.finite(place, x)?;
        if !(x > 0.0 && x <= 180.0) {
            return Err(self.err(
                place,
                format!("a cone angle must be in (0, 180] degrees, got {x}"),
            ));
        }
        Ok(x)
    }

    pub(super) fn range(&self, place: &str, x: f64) -> Result<f64> {
        let x = self.finite(place, x)?;
        if x <= 0.0 {
            return Err(self.err(place, format!("a range must be > 0, got {x}")));
        }
        Ok(x)
    }

    pub(super) fn absent<T>(&self, place: &str, v: &Option<T>, kind: &str) -> Result<()> {
        match v {
            Some(_) => Err(self.err(place, format!("not a field of a {kind} light"))),
            None => Ok(()),
        }
    }

    pub(super) fn required<T: Copy>(&self, place: &str, v: Option<T>, kind: &str) -> Result<T> {
        v.ok_or_else(|| self.err(place, format!("a {kind} light needs this field")))
    }
}
