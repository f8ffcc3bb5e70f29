//! Layered TOML configs: tables merged key by key, each layer over the ones before it, with the
//! layer that set each key remembered so that an error can name the file, preset or flag that
//! wrote the offending key. The scene configs (a built-in default under a user's file under a
//! dataset config's overrides) and the dataset configs (`datasets/src/config.rs`) both use it.

use std::collections::BTreeMap;

/// The merged table of a stack of layers and which layer set each key.
#[derive(Clone, Debug, Default)]
pub struct Layers {
    pub table: toml::Table,
    /// Dotted key path → the layer that set it; a table merged into keeps its first layer.
    origins: BTreeMap<String, String>,
    /// Keys whose tables replace, rather than merge with, the value below them.
    replaced_whole: &'static [&'static str],
}

impl Layers {
    pub fn new() -> Layers {
        Layers::default()
    }

    /// Layers in which a table under one of `keys` replaces the one below it whole.
    pub fn replacing_whole(keys: &'static [&'static str]) -> Layers {
        Layers {
            replaced_whole: keys,
            ..Layers::default()
        }
    }

    /// Puts `table` over the layers so far.
    pub fn push(&mut self, table: toml::Table, origin: &str) {
        merge(
            &mut self.table,
            table,
            "",
            origin,
            &mut self.origins,
            self.replaced_whole,
        );
    }

    /// Puts one dotted key over the layers so far.
    pub fn set(&mut self, key: &str, value: toml::Value, origin: &str) {
        let mut t = toml::Table::new();
        let parts: Vec<&str> = key.split('.').collect();
        let mut value = value;
        for p in parts[1..].iter().rev() {
            let mut inner = toml::Table::new();
            inner.insert((*p).to_owned(), value);
            value = toml::Value::Table(inner);
        }
        t.insert(parts[0].to_owned(), value);
        self.push(t, origin);
    }

    /// The layer that set `key` (or the nearest enclosing table), if any did.
    pub fn origin(&self, key: &str) -> Option<&str> {
        let mut k = key;
        loop {
            if let Some(o) = self.origins.get(k) {
                return Some(o);
            }
            k = k.rsplit_once('.')?.0;
        }
    }

    /// The dotted paths whose value (not merely an enclosing table) `origin` set.
    pub fn set_by<'a>(&'a self, origin: &'a str) -> impl Iterator<Item = &'a str> {
        self.origins
            .iter()
            .filter(move |(_, o)| o.as_str() == origin)
            .map(|(k, _)| k.as_str())
    }

    /// The value at a dotted key, if set.
    pub fn lookup(&self, key: &str) -> Option<&toml::Value> {
        lookup(&self.table, key)
    }
}

/// Merges `from` into `into`: tables key by key (except under `replaced_whole`), any other value
/// replaces the one below. Records in `origins` the dotted path of each key `from` sets.
pub fn merge(
    into: &mut toml::Table,
    from: toml::Table,
    prefix: &str,
    origin: &str,
    origins: &mut BTreeMap<String, String>,
    replaced_whole: &[&str],
) {
    for (k, v) in from {
        let path = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match (into.get_mut(&k), v) {
            (Some(toml::Value::Table(a)), toml::Value::Table(b)) if !replaced_whole.contains(&k.as_str()) => {
                origins.entry(path.clone()).or_insert_with(|| origin.to_owned());
                merge(a, b, &path, origin, origins, replaced_whole);
            }
            (_, v) => {
                origins.retain(|key, _| !(key == &path || key.starts_with(&format!("{path}."))));
                origins.insert(path, origin.to_owned());
                into.insert(k, v);
            }
        }
    }
}

/// Looks up `a.b.c` in a table.
pub fn lookup<'a>(table: &'a toml::Table, key: &str) -> Option<&'a toml::Value> {
    let mut parts = key.split('.');
    let mut v = table.get(parts.next()?)?;
    for p in parts {
        v = v.as_table()?.get(p)?;
    }
    Some(v)
}

/// Fills the keys that a parsed text leaves out from a lower layer, table by table, keeping the
/// text's own spans, so that a typed parse of the result reports its errors at the lines and
/// columns of the text.
pub fn fill_spanned<'i>(into: &mut toml::de::DeTable<'i>, from: toml::de::DeTable<'i>) {
    for (k, v) in from {
        match into.get_mut(k.get_ref().as_ref()) {
            Some(mine) => {
                if let (toml::de::DeValue::Table(a), toml::de::DeValue::Table(b)) = (mine.get_mut(), v.into_inner()) {
                    fill_spanned(a, b);
                }
            }
            None => {
                into.insert(k, v);
            }
        }
    }
}
