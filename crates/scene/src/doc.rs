//! A small typed walker over toml's spanned document tree: every value keeps its byte span, every key
//! access is checked against the table's allowed keys, and every mistake becomes a [`SceneError`] with the
//! line and column of the offending key or value.

use std::ops::Range;

use nalgebra::Vector3;
use toml::de::{DeTable, DeValue};

use crate::error::{SceneError, SceneErrorKind};

type Spanned<T> = toml::Spanned<T>;

/// The scene text with its name, for turning byte offsets into `line:column`.
pub(crate) struct Doc<'s> {
    pub name: String,
    pub text: &'s str,
    line_starts: Vec<usize>,
}

impl<'s> Doc<'s> {
    pub fn new(name: &str, text: &'s str) -> Doc<'s> {
        let mut line_starts = vec![0];
        line_starts.extend(text.match_indices('\n').map(|(i, _)| i + 1));
        Doc {
            name: name.to_string(),
            text,
            line_starts,
        }
    }

    /// 1-based line and column (in characters) of byte `offset`.
    pub fn position(&self, offset: usize) -> (usize, usize) {
        let offset = offset.min(self.text.len());
        let line = self.line_starts.partition_point(|&s| s <= offset) - 1;
        let start = self.line_starts[line];
        let col = self
            .text
            .get(start..offset)
            .map_or(offset - start, |s| s.chars().count());
        (line + 1, col + 1)
    }

    pub fn error_at(&self, offset: Option<usize>, kind: SceneErrorKind) -> SceneError {
        SceneError::new(self.name.clone(), offset.map(|o| self.position(o)), kind)
    }

    pub fn error(&self, span: &Range<usize>, kind: SceneErrorKind) -> SceneError {
        self.error_at(Some(span.start), kind)
    }

    /// The byte offset of the value at `path` in the text (a table's key, then an array's index as a
    /// number: `["pin", "1", "release_at"]`), for errors found after parsing. `None` if the text does
    /// not parse or has no such value.
    pub fn offset_of(&self, path: &[&str]) -> Option<usize> {
        let root = DeTable::parse(self.text).ok()?;
        let (first, rest) = path.split_first()?;
        let mut value = root.get_ref().get(*first)?;
        for part in rest {
            value = match value.get_ref() {
                DeValue::Array(items) => items.get(part.parse::<usize>().ok()?)?,
                DeValue::Table(t) => t.get(*part)?,
                _ => return None,
            };
        }
        Some(value.span().start)
    }
}

/// The closest of `candidates` to `word` by edit distance, if close enough to be a likely typo.
pub(crate) fn closest<'c>(word: &str, candidates: &[&'c str]) -> Option<&'c str> {
    let limit = (word.chars().count() / 3).max(2);
    candidates
        .iter()
        .map(|c| (levenshtein(word, c), *c))
        .filter(|(d, _)| *d <= limit)
        .min_by_key(|(d, _)| *d)
        .map(|(_, c)| c)
}

/// Levenshtein distance over characters, case-insensitive.
pub(crate) fn levenshtein(a: &str, b: &str) -> usize {
    let a: Vec<char> = a.to_lowercase().chars().collect();
    let b: Vec<char> = b.to_lowercase().chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    let mut cur = vec![0; b.len() + 1];
    for i in 1..=a.len() {
        cur[0] = i;
        for j in 1..=b.len() {
            let sub = prev[j - 1] + usize::from(a[i - 1] != b[j - 1]);
            cur[j] = sub.min(prev[j] + 1).min(cur[j - 1] + 1);
        }
        std::mem::swap(&mut prev, &mut cur);
    }
    prev[b.len()]
}

fn type_name(v: &DeValue<'_>) -> String {
    let t = match v {
        DeValue::String(_) => "a string",
        DeValue::Integer(_) => "an integer",
        DeValue::Float(_) => "a float",
        DeValue::Boolean(_) => "a boolean",
        DeValue::Datetime(_) => "a date-time",
        DeValue::Array(_) => "an array",
        DeValue::Table(_) => "a table",
    };
    match v {
        DeValue::String(s) => format!("{t} (\"{s}\")"),
        DeValue::Integer(i) => format!("{t} ({})", i.as_str()),
        DeValue::Float(f) => format!("{t} ({})", f.as_str()),
        DeValue::Boolean(b) => format!("{t} ({b})"),
        _ => t.to_string(),
    }
}

/// A table of the scene, with its dotted path for messages (`energy[2]`, `solve`, `mesh.grid`).
#[derive(Clone)]
pub(crate) struct Table<'d, 'a> {
    pub doc: &'d Doc<'a>,
    table: &'a DeTable<'a>,
    span: Range<usize>,
    path: String,
}

/// One value with its key path.
pub(crate) struct Value<'d, 'a> {
    pub doc: &'d Doc<'a>,
    pub value: &'a Spanned<DeValue<'a>>,
    pub key: String,
}

impl<'d, 'a> Table<'d, 'a> {
    pub fn new(doc: &'d Doc<'a>, table: &'a DeTable<'a>, span: Range<usize>, path: &str) -> Self {
        Table {
            doc,
            table,
            span,
            path: path.to_string(),
        }
    }

    /// The table's name in messages: `the top level` or `[path]`.
    pub fn describe(&self) -> String {
        if self.path.is_empty() {
            "the top level".to_string()
        } else {
            format!("`{}`", self.path)
        }
    }

    pub fn span(&self) -> &Range<usize> {
        &self.span
    }

    /// The full key path of `key` in this table.
    pub fn key(&self, key: &str) -> String {
        if self.path.is_empty() {
            key.to_string()
        } else {
            format!("{}.{key}", self.path)
        }
    }

    /// Entries in file order.
    fn entries(
        &self,
    ) -> Vec<(
        &'a Spanned<std::borrow::Cow<'a, str>>,
        &'a Spanned<DeValue<'a>>,
    )> {
        let mut e: Vec<_> = self.table.iter().collect();
        e.sort_by_key(|(k, _)| k.span().start);
        e
    }

    /// The first key (in file order) not in `allowed`, as an error with the closest allowed key.
    pub fn check_keys(&self, allowed: &[&str]) -> Result<(), SceneError> {
        for (k, _) in self.entries() {
            let key: &str = k.get_ref();
            if !allowed.contains(&key) {
                return Err(self.doc.error(
                    &k.span(),
                    SceneErrorKind::UnknownKey {
                        key: key.to_string(),
                        table: self.describe(),
                        allowed: allowed.join(", "),
                        suggestion: closest(key, allowed).map(str::to_string),
                    },
                ));
            }
        }
        Ok(())
    }

    pub fn has(&self, key: &str) -> bool {
        self.table.contains_key(key)
    }

    pub fn get(&self, key: &str) -> Option<Value<'d, 'a>> {
        self.table.get(key).map(|value| Value {
            doc: self.doc,
            value,
            key: self.key(key),
        })
    }

    /// The span of `key` itself (its name), for errors about the key.
    pub fn key_span(&self, key: &str) -> Option<Range<usize>> {
        self.table.get_key_value(key).map(|(k, _)| k.span())
    }

    pub fn missing(&self, key: &str, hint: &str) -> SceneError {
        self.doc.error(
            &self.span,
            SceneErrorKind::MissingKey {
                key: key.to_string(),
                table: self.describe(),
                hint: hint.to_string(),
            },
        )
    }

    pub fn req(&self, key: &str, hint: &str) -> Result<Value<'d, 'a>, SceneError> {
        self.get(key).ok_or_else(|| self.missing(key, hint))
    }

    /// At most one of `keys` may be present; returns the one that is, if any.
    pub fn one_of(
        &self,
        keys: &[&'static str],
        hint: &str,
    ) -> Result<Option<&'static str>, SceneError> {
        let present: Vec<&'static str> = keys.iter().copied().filter(|k| self.has(k)).collect();
        if present.len() > 1 {
            let span = self
                .key_span(present[1])
                .unwrap_or_else(|| self.span.clone());
            return Err(self.doc.error(
                &span,
                SceneErrorKind::Conflict {
                    key: self.key(present[1]),
                    other: self.key(present[0]),
                    hint: hint.to_string(),
                },
            ));
        }
        Ok(present.first().copied())
    }

    pub fn opt_f64(&self, key: &str) -> Result<Option<(f64, Range<usize>)>, SceneError> {
        self.get(key).map(|v| Ok((v.f64()?, v.span()))).transpose()
    }

    pub fn conflict(&self, key: &str, other: &str, hint: &str) -> SceneError {
        let span = self.key_span(key).unwrap_or_else(|| self.span.clone());
        self.doc.error(
            &span,
            SceneErrorKind::Conflict {
                key: self.key(key),
                other: self.key(other),
                hint: hint.to_string(),
            },
        )
    }
}

impl<'d, 'a> Value<'d, 'a> {
    pub fn span(&self) -> Range<usize> {
        self.value.span()
    }

    pub fn error(&self, kind: SceneErrorKind) -> SceneError {
        self.doc.error(&self.value.span(), kind)
    }

    pub fn wrong_type(&self, expected: &str) -> SceneError {
        self.error(SceneErrorKind::WrongType {
            key: self.key.clone(),
            expected: expected.to_string(),
            found: type_name(self.value.get_ref()),
        })
    }

    pub fn out_of_range(&self, value: impl std::fmt::Display, allowed: &str) -> SceneError {
        self.error(SceneErrorKind::OutOfRange {
            key: self.key.clone(),
            value: value.to_string(),
            allowed: allowed.to_string(),
        })
    }

    /// A float; integers are accepted (`1` is `1.0`). NaN and infinities are rejected here.
    pub fn f64(&self) -> Result<f64, SceneError> {
        let v = match self.value.get_ref() {
            DeValue::Float(f) => f.as_str().replace('_', "").parse::<f64>().ok(),
            DeValue::Integer(i) => i64::from_str_radix(&i.as_str().replace('_', ""), i.radix())
                .ok()
                .map(|i| i as f64),
            _ => return Err(self.wrong_type("a number")),
        };
        match v {
            Some(v) if v.is_finite() => Ok(v),
            Some(v) => Err(self.out_of_range(v, "a finite number")),
            None => Err(self.wrong_type("a number")),
        }
    }

    /// A non-negative integer.
    pub fn usize(&self) -> Result<usize, SceneError> {
        match self.value.get_ref() {
            DeValue::Integer(i) => {
                let raw = i.as_str().replace('_', "");
                match i64::from_str_radix(&raw, i.radix()) {
                    Ok(v) if v >= 0 => usize::try_from(v)
                        .map_err(|_| self.out_of_range(v, "an integer that fits the machine")),
                    Ok(v) => Err(self.out_of_range(v, "an integer >= 0")),
                    Err(_) => Err(self.out_of_range(raw, "an integer below 2^63")),
                }
            }
            _ => Err(self.wrong_type("an integer")),
        }
    }

    pub fn bool(&self) -> Result<bool, SceneError> {
        match self.value.get_ref() {
            DeValue::Boolean(b) => Ok(*b),
            _ => Err(self.wrong_type("true or false")),
        }
    }

    pub fn str(&self) -> Result<&'a str, SceneError> {
        match self.value.get_ref() {
            DeValue::String(s) => Ok(s.as_ref()),
            _ => Err(self.wrong_type("a string")),
        }
    }

    pub fn table(&self) -> Result<Table<'d, 'a>, SceneError> {
        match self.value.get_ref() {
            DeValue::Table(t) => Ok(Table {
                doc: self.doc,
                table: t,
                span: self.value.span(),
                path: self.key.clone(),
            }),
            _ => Err(self.wrong_type("a table")),
        }
    }

    /// The elements of an array, each with the key `key[i]`.
    pub fn array(&self) -> Result<Vec<Value<'d, 'a>>, SceneError> {
        match self.value.get_ref() {
            DeValue::Array(a) => Ok(a
                .iter()
                .enumerate()
                .map(|(i, value)| Value {
                    doc: self.doc,
                    value,
                    key: format!("{}[{i}]", self.key),
                })
                .collect()),
            _ => Err(self.wrong_type("an array")),
        }
    }

    /// An array of exactly `n` numbers.
    pub fn numbers<const N: usize>(&self) -> Result<[f64; N], SceneError> {
        let items = self
            .array()
            .map_err(|_| self.wrong_type(&format!("an array of {N} numbers")))?;
        if items.len() != N {
            return Err(
                self.wrong_type(&format!("an array of {N} numbers (it has {})", items.len()))
            );
        }
        let mut out = [0.0; N];
        for (o, v) in out.iter_mut().zip(&items) {
            *o = v.f64()?;
        }
        Ok(out)
    }

    pub fn vec3(&self) -> Result<Vector3<f64>, SceneError> {
        Ok(Vector3::from(self.numbers::<3>()?))
    }

    /// An array of exactly `n` non-negative integers.
    pub fn counts<const N: usize>(&self) -> Result<[usize; N], SceneError> {
        let items = self
            .array()
            .map_err(|_| self.wrong_type(&format!("an array of {N} integers")))?;
        if items.len() != N {
            return Err(self.wrong_type(&format!(
                "an array of {N} integers (it has {})",
                items.len()
            )));
        }
        let mut out = [0; N];
        for (o, v) in out.iter_mut().zip(&items) {
            *o = v.usize()?;
        }
        Ok(out)
    }

    /// One of `names`, or an [`SceneErrorKind::UnknownName`] with the closest.
    pub fn name(
        &self,
        what: &'static str,
        names: &[&'static str],
    ) -> Result<&'static str, SceneError> {
        let s = self.str()?;
        names.iter().copied().find(|n| *n == s).ok_or_else(|| {
            self.error(SceneErrorKind::UnknownName {
                what,
                key: self.key.clone(),
                value: s.to_string(),
                allowed: names.join(", "),
                suggestion: closest(s, names).map(str::to_string),
            })
        })
    }
}
