//! Finding a non-finite number anywhere in a value, through its `Serialize`
//! implementation: for a model's `Model::validate_state` (this module is a leaf: it knows no model).

use serde::ser::{self, Serialize};
use std::fmt;

/// `Ok` if every `f32`/`f64` inside `value` is finite; else `Err` naming the
/// first one that is not by its path (`plant.state.twist.v = NaN`), with
/// `what` as the first segment.
pub fn all_finite<T: Serialize + ?Sized>(what: &str, value: &T) -> Result<(), String> {
    let mut path = vec![what.to_string()];
    match value.serialize(Finder { path: &mut path }) {
        Ok(()) => Ok(()),
        Err(Found(message)) => Err(message),
    }
}

/// Why the walk stopped: the message, or the serializer's own error.
#[derive(Debug)]
struct Found(String);

impl fmt::Display for Found {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for Found {}

impl ser::Error for Found {
    fn custom<T: fmt::Display>(msg: T) -> Self {
        Found(msg.to_string())
    }
}

struct Finder<'a> {
    path: &'a mut Vec<String>,
}

impl Finder<'_> {
    fn float(self, x: f64) -> Result<(), Found> {
        if x.is_finite() {
            Ok(())
        } else {
            Err(Found(format!("{} = {x} is not finite", self.path.join("."))))
        }
    }

    fn at<T: Serialize + ?Sized>(&mut self, segment: String, value: &T) -> Result<(), Found> {
        self.path.push(segment);
        let r = value.serialize(Finder { path: self.path });
        self.path.pop();
        r
    }
}

/// The compound walkers: each element under its index or field name.
struct Compound<'a> {
    finder: Finder<'a>,
    index: usize,
    /// Under an enum variant whose name was pushed onto the path.
    variant: bool,
}

impl Compound<'_> {
    fn element<T: Serialize + ?Sized>(&mut self, value: &T) -> Result<(), Found> {
        let i = self.index;
        self.index += 1;
        self.finder.at(format!("{i}"), value)
    }
}

macro_rules! ok {
    ($($name:ident($($t:ty),*)),* $(,)?) => {
        $(fn $name(self, $(_: $t),*) -> Result<(), Found> { Ok(()) })*
    };
}

impl<'a> ser::Serializer for Finder<'a> {
    type Ok = ();
    type Error = Found;
    type SerializeSeq = Compound<'a>;
    type SerializeTuple = Compound<'a>;
    type SerializeTupleStruct = Compound<'a>;
    type SerializeTupleVariant = Compound<'a>;
    type SerializeMap = Compound<'a>;
    type SerializeStruct = Compound<'a>;
    type SerializeStructVariant = Compound<'a>;

    ok!(
        serialize_bool(bool),
        serialize_i8(i8),
        serialize_i16(i16),
        serialize_i32(i32),
        serialize_i64(i64),
        serialize_u8(u8),
        serialize_u16(u16),
        serialize_u32(u32),
        serialize_u64(u64),
        serialize_char(char),
        serialize_str(&str),
        serialize_bytes(&[u8]),
        serialize_none(),
        serialize_unit(),
        serialize_unit_struct(&'static str),
        serialize_unit_variant(&'static str, u32, &'static str),
    );

    fn serialize_f32(self, v: f32) -> Result<(), Found> {
        self.float(f64::from(v))
    }
    fn serialize_f64(self, v: f64) -> Result<(), Found> {
        self.float(v)
    }
    fn serialize_some<T: Serialize + ?Sized>(self, value: &T) -> Result<(), Found> {
        value.serialize(self)
    }
    fn serialize_newtype_struct<T: Serialize + ?Sized>(self, _: &'static str, value: &T) -> Result<(), Found> {
        value.serialize(self)
    }
    fn serialize_newtype_variant<T: Serialize + ?Sized>(
        mut self,
        _: &'static str,
        _: u32,
        variant: &'static str,
        value: &T,
    ) -> Result<(), Found> {
        self.at(variant.to_string(), value)
    }
    fn serialize_seq(self, _: Option<usize>) -> Result<Compound<'a>, Found> {
        Ok(Compound { finder: self, index: 0, variant: false })
    }
    fn serialize_tuple(self, _: usize) -> Result<Compound<'a>, Found> {
        Ok(Compound { finder: self, index: 0, variant: false })
    }
    fn serialize_tuple_struct(self, _: &'static str, _: usize) -> Result<Compound<'a>, Found> {
        Ok(Compound { finder: self, index: 0, variant: false })
    }
    fn serialize_tuple_variant(
        self,
        _: &'static str,
        _: u32,
        variant: &'static str,
        _: usize,
    ) -> Result<Compound<'a>, Found> {
        self.path.push(variant.to_string());
        Ok(Compound { finder: self, index: 0, variant: true })
    }
    fn serialize_map(self, _: Option<usize>) -> Result<Compound<'a>, Found> {
        Ok(Compound { finder: self, index: 0, variant: false })
    }
    fn serialize_struct(self, _: &'static str, _: usize) -> Result<Compound<'a>, Found> {
        Ok(Compound { finder: self, index: 0, variant: false })
    }
    fn serialize_struct_variant(
        self,
        _: &'static str,
        _: u32,
        variant: &'static str,
        _: usize,
    ) -> Result<Compound<'a>, Found> {
        self.path.push(variant.to_string());
        Ok(Compound { finder: self, index: 0, variant: true })
    }
}

impl Compound<'_> {
    /// Ends a compound; a variant's compound pops its variant name.
    fn finish(self) -> Result<(), Found> {
        if self.variant {
            self.finder.path.pop();
        }
        Ok(())
    }

    fn field<T: Serialize + ?Sized>(&mut self, key: &'static str, value: &T) -> Result<(), Found> {
        self.finder.at(key.to_string(), value)
    }
}

impl ser::SerializeSeq for Compound<'_> {
    type Ok = ();
    type Error = Found;
    fn serialize_element<T: Serialize + ?Sized>(&mut self, value: &T) -> Result<(), Found> {
        self.element(value)
    }
    fn end(self) -> Result<(), Found> {
        self.finish()
    }
}

impl ser::SerializeTuple for Compound<'_> {
    type Ok = ();
    type Error = Found;
    fn serialize_element<T: Serialize + ?Sized>(&mut self, value: &T) -> Result<(), Found> {
        self.element(value)
    }
    fn end(self) -> Result<(), Found> {
        self.finish()
    }
}

impl ser::SerializeTupleStruct for Compound<'_> {
    type Ok = ();
    type Error = Found;
    fn serialize_field<T: Serialize + ?Sized>(&mut self, value: &T) -> Result<(), Found> {
        self.element(value)
    }
    fn end(self) -> Result<(), Found> {
        self.finish()
    }
}

impl ser::SerializeTupleVariant for Compound<'_> {
    type Ok = ();
    type Error = Found;
    fn serialize_field<T: Serialize + ?Sized>(&mut self, value: &T) -> Result<(), Found> {
        self.element(value)
    }
    fn end(self) -> Result<(), Found> {
        self.finish()
    }
}

impl ser::SerializeMap for Compound<'_> {
    type Ok = ();
    type Error = Found;
    fn serialize_key<T: Serialize + ?Sized>(&mut self, key: &T) -> Result<(), Found> {
        self.finder.at("key".to_string(), key)
    }
    fn serialize_value<T: Serialize + ?Sized>(&mut self, value: &T) -> Result<(), Found> {
        self.element(value)
    }
    fn end(self) -> Result<(), Found> {
        self.finish()
    }
}

impl ser::SerializeStruct for Compound<'_> {
    type Ok = ();
    type Error = Found;
    fn serialize_field<T: Serialize + ?Sized>(&mut self, key: &'static str, value: &T) -> Result<(), Found> {
        self.field(key, value)
    }
    fn end(self) -> Result<(), Found> {
        self.finish()
    }
}

impl ser::SerializeStructVariant for Compound<'_> {
    type Ok = ();
    type Error = Found;
    fn serialize_field<T: Serialize + ?Sized>(&mut self, key: &'static str, value: &T) -> Result<(), Found> {
        self.field(key, value)
    }
    fn end(self) -> Result<(), Found> {
        self.finish()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde::Serialize;

    #[derive(Serialize)]
    enum Shape {
        Circle { r: f64 },
        Pair(f64, f64),
    }

    #[derive(Serialize)]
    struct Outer {
        a: f64,
        list: Vec<[f64; 2]>,
        maybe: Option<f64>,
        shape: Shape,
        name: String,
    }

    fn outer() -> Outer {
        Outer {
            a: 1.0,
            list: vec![[0.0, 1.0], [2.0, 3.0]],
            maybe: Some(4.0),
            shape: Shape::Circle { r: 1.0 },
            name: "x".into(),
        }
    }

    #[test]
    fn finds_the_first_non_finite_number_by_its_path() {
        assert_eq!(all_finite("m", &outer()), Ok(()));
        let mut o = outer();
        o.list[1][0] = f64::NAN;
        assert_eq!(all_finite("m", &o).unwrap_err(), "m.list.1.0 = NaN is not finite");
        let mut o = outer();
        o.maybe = Some(f64::INFINITY);
        assert_eq!(all_finite("m", &o).unwrap_err(), "m.maybe = inf is not finite");
        let mut o = outer();
        o.shape = Shape::Circle { r: f64::NEG_INFINITY };
        assert_eq!(all_finite("m", &o).unwrap_err(), "m.shape.Circle.r = -inf is not finite");
        o.shape = Shape::Pair(0.0, f64::NAN);
        assert_eq!(all_finite("m", &o).unwrap_err(), "m.shape.Pair.1 = NaN is not finite");
    }
}
