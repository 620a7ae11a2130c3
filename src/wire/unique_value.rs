//! Members read with no object member twice: free-form JSON (a batch's base vehicle, its
//! full vehicles, a point's patch when it is merged as JSON) and maps keyed by name (the
//! weights). serde_json's `Value` and serde's maps keep the last of two equal keys and drop
//! the first without a word; a typed document refuses the second (`duplicate field`), and so
//! must these, at the same pointer.

use serde::de::{
    Deserialize, DeserializeOwned, Deserializer, Error, IntoDeserializer, MapAccess, SeqAccess,
    Visitor,
};
use serde_json::{Map, Number, Value};
use std::collections::BTreeMap;
use std::fmt;
use std::marker::PhantomData;

/// A JSON value in which no object has a member twice.
#[derive(Debug, Clone, PartialEq)]
pub struct UniqueValue(pub Value);

impl<'de> Deserialize<'de> for UniqueValue {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        deserializer.deserialize_any(UniqueVisitor)
    }
}

/// Builds a [`Value`] as serde_json's own visitor does, refusing a repeated member.
struct UniqueVisitor;

impl<'de> Visitor<'de> for UniqueVisitor {
    type Value = UniqueValue;

    fn expecting(&self, formatter: &mut fmt::Formatter) -> fmt::Result {
        formatter.write_str("any JSON value")
    }

    fn visit_bool<E: Error>(self, value: bool) -> Result<UniqueValue, E> {
        Ok(UniqueValue(Value::Bool(value)))
    }

    fn visit_i64<E: Error>(self, value: i64) -> Result<UniqueValue, E> {
        Ok(UniqueValue(Value::Number(value.into())))
    }

    fn visit_u64<E: Error>(self, value: u64) -> Result<UniqueValue, E> {
        Ok(UniqueValue(Value::Number(value.into())))
    }

    fn visit_f64<E: Error>(self, value: f64) -> Result<UniqueValue, E> {
        Ok(UniqueValue(
            Number::from_f64(value).map_or(Value::Null, Value::Number),
        ))
    }

    fn visit_str<E: Error>(self, value: &str) -> Result<UniqueValue, E> {
        Ok(UniqueValue(Value::String(value.to_string())))
    }

    fn visit_string<E: Error>(self, value: String) -> Result<UniqueValue, E> {
        Ok(UniqueValue(Value::String(value)))
    }

    fn visit_unit<E: Error>(self) -> Result<UniqueValue, E> {
        Ok(UniqueValue(Value::Null))
    }

    fn visit_none<E: Error>(self) -> Result<UniqueValue, E> {
        Ok(UniqueValue(Value::Null))
    }

    fn visit_some<D: Deserializer<'de>>(self, deserializer: D) -> Result<UniqueValue, D::Error> {
        UniqueValue::deserialize(deserializer)
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut items: A) -> Result<UniqueValue, A::Error> {
        let mut list = Vec::with_capacity(items.size_hint().unwrap_or(0));
        while let Some(UniqueValue(item)) = items.next_element()? {
            list.push(item);
        }
        Ok(UniqueValue(Value::Array(list)))
    }

    fn visit_map<A: MapAccess<'de>>(self, mut members: A) -> Result<UniqueValue, A::Error> {
        let mut object = Map::new();
        while let Some(key) = members.next_key::<String>()? {
            if object.contains_key(&key) {
                // The wording of serde's derived structs, which the pointer of a fault
                // completes with the member's name.
                return Err(A::Error::custom(format_args!("duplicate field `{key}`")));
            }
            let UniqueValue(value) = members.next_value()?;
            object.insert(key, value);
        }
        Ok(UniqueValue(Value::Object(object)))
    }
}

/// Reads an optional free-form member with no object member twice.
pub(crate) fn optional_unique<'de, D: Deserializer<'de>>(
    deserializer: D,
) -> Result<Option<Value>, D::Error> {
    Option::<UniqueValue>::deserialize(deserializer).map(|value| value.map(|UniqueValue(v)| v))
}

/// Reads a map keyed by name with no key twice.
pub(crate) fn unique_keys<'de, D, K, V>(deserializer: D) -> Result<BTreeMap<K, V>, D::Error>
where
    D: Deserializer<'de>,
    K: DeserializeOwned + Ord,
    V: Deserialize<'de>,
{
    /// Builds the map, refusing a key given twice.
    struct Keys<K, V>(PhantomData<(K, V)>);

    impl<'de, K: DeserializeOwned + Ord, V: Deserialize<'de>> Visitor<'de> for Keys<K, V> {
        type Value = BTreeMap<K, V>;

        fn expecting(&self, formatter: &mut fmt::Formatter) -> fmt::Result {
            formatter.write_str("an object")
        }

        fn visit_map<A: MapAccess<'de>>(self, mut members: A) -> Result<Self::Value, A::Error> {
            let mut names: Vec<String> = Vec::new();
            let mut map = BTreeMap::new();
            while let Some(name) = members.next_key::<String>()? {
                if names.contains(&name) {
                    return Err(A::Error::custom(format_args!("duplicate field `{name}`")));
                }
                let key = K::deserialize(name.as_str().into_deserializer())?;
                names.push(name);
                map.insert(key, members.next_value()?);
            }
            Ok(map)
        }
    }

    deserializer.deserialize_map(Keys(PhantomData))
}

#[cfg(test)]
mod tests {
    use super::UniqueValue;
    use serde_json::{Value, json};

    #[test]
    fn a_value_is_read_as_serde_json_reads_it() {
        let text =
            r#"{"a": [1, -2, 2.5, 1e300, "x", null, true, {"b": {}}], "c": 18446744073709551615}"#;
        let UniqueValue(read) = serde_json::from_str(text).expect("JSON");
        let expected: Value = serde_json::from_str(text).expect("JSON");
        assert_eq!(read, expected);
        assert_eq!(read["a"][7], json!({"b": {}}));
    }

    #[test]
    fn a_member_given_twice_is_refused_at_its_object() {
        for text in [
            r#"{"mass": 1, "mass": 2}"#,
            r#"{"engines": [{"name": "A", "name": "B"}]}"#,
        ] {
            let mut reader = serde_json::Deserializer::from_str(text);
            let error = serde_path_to_error::deserialize::<_, UniqueValue>(&mut reader)
                .expect_err("refused");
            assert!(
                error.inner().to_string().contains("duplicate field `"),
                "{error}"
            );
            let expected = if text.contains("engines") {
                "engines[0]"
            } else {
                "."
            };
            assert_eq!(error.path().to_string(), expected, "{text}");
        }
    }
}
