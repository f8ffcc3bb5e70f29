//! JSON with exactly parsed numbers. serde_json (without its `float_roundtrip` feature, which
//! would change every crate's build) may parse a 17-digit float one ulp away from the value that
//! was written; then a config read back from `manifest.json` is not bit for bit the config that
//! wrote the dataset, and nothing derived from it (scene, ego trajectory, vehicle data) can be
//! compared exactly. This reads JSON into a `serde_json::Value` whose floats are Rust's correctly
//! rounded `f64::from_str` of the text, so that what `to_json_pretty` wrote reads back bit for
//! bit. Strings are decoded by serde_json itself; the grammar is strict JSON.

use serde_json::{Map, Number, Value};

/// Nesting deeper than this is refused (as serde_json does), so that no input overflows the stack.
const MAX_DEPTH: usize = 128;

/// Parses `bytes` as one JSON value, numbers exactly. The error says where (byte offset).
pub fn parse_exact(bytes: &[u8]) -> Result<Value, String> {
    let mut p = Parser { b: bytes, i: 0 };
    p.ws();
    let v = p.value(0)?;
    p.ws();
    if p.i != p.b.len() {
        return Err(p.err("trailing characters"));
    }
    Ok(v)
}

struct Parser<'a> {
    b: &'a [u8],
    i: usize,
}

impl Parser<'_> {
    fn err(&self, what: &str) -> String {
        format!("{what} at byte {}", self.i)
    }

    fn peek(&self) -> Option<u8> {
        self.b.get(self.i).copied()
    }

    fn ws(&mut self) {
        while matches!(self.peek(), Some(b' ' | b'\t' | b'\n' | b'\r')) {
            self.i += 1;
        }
    }

    fn expect(&mut self, c: u8) -> Result<(), String> {
        if self.peek() == Some(c) {
            self.i += 1;
            Ok(())
        } else {
            Err(self.err(&format!("expected `{}`", c as char)))
        }
    }

    fn literal(&mut self, word: &[u8], v: Value) -> Result<Value, String> {
        if self.b[self.i..].starts_with(word) {
            self.i += word.len();
            Ok(v)
        } else {
            Err(self.err("expected a value"))
        }
    }

    fn value(&mut self, depth: usize) -> Result<Value, String> {
        if depth > MAX_DEPTH {
            return Err(self.err("nested too deeply"));
        }
        match self.peek() {
            None => Err(self.err("unexpected end")),
            Some(b'{') => {
                let mut map = Map::new();
                self.items(b'}', |p| {
                    let key = p.string()?;
                    p.ws();
                    p.expect(b':')?;
                    p.ws();
                    let v = p.value(depth + 1)?;
                    map.insert(key, v);
                    Ok(())
                })?;
                Ok(Value::Object(map))
            }
            Some(b'[') => {
                let mut list = Vec::new();
                self.items(b']', |p| {
                    list.push(p.value(depth + 1)?);
                    Ok(())
                })?;
                Ok(Value::Array(list))
            }
            Some(b'"') => self.string().map(Value::String),
            Some(b't') => self.literal(b"true", Value::Bool(true)),
            Some(b'f') => self.literal(b"false", Value::Bool(false)),
            Some(b'n') => self.literal(b"null", Value::Null),
            Some(b'-' | b'0'..=b'9') => self.number(),
            Some(_) => Err(self.err("expected a value")),
        }
    }

    /// An object's or array's items, from its opening bracket to `close`, each read by `item`.
    fn items(&mut self, close: u8, mut item: impl FnMut(&mut Self) -> Result<(), String>) -> Result<(), String> {
        self.i += 1;
        self.ws();
        if self.peek() == Some(close) {
            self.i += 1;
            return Ok(());
        }
        loop {
            self.ws();
            item(self)?;
            self.ws();
            match self.peek() {
                Some(b',') => self.i += 1,
                Some(c) if c == close => {
                    self.i += 1;
                    return Ok(());
                }
                _ => return Err(self.err(&format!("expected `,` or `{}`", close as char))),
            }
        }
    }

    /// A string token, decoded by serde_json (escapes, surrogates, control characters).
    fn string(&mut self) -> Result<String, String> {
        let start = self.i;
        self.expect(b'"')?;
        loop {
            match self.peek() {
                None => return Err(self.err("unterminated string")),
                Some(b'"') => break,
                Some(b'\\') => self.i += 2,
                Some(_) => self.i += 1,
            }
        }
        self.i += 1;
        let token = self
            .b
            .get(start..self.i)
            .ok_or_else(|| self.err("unterminated string"))?;
        serde_json::from_slice(token).map_err(|e| format!("{e} in the string at byte {start}"))
    }

    /// A number token: integers as serde_json reads them (u64, else i64, else f64), everything
    /// else by `f64::from_str`, which rounds correctly.
    fn number(&mut self) -> Result<Value, String> {
        let start = self.i;
        let digits = |p: &mut Parser| {
            let s = p.i;
            while matches!(p.peek(), Some(b'0'..=b'9')) {
                p.i += 1;
            }
            p.i > s
        };
        if self.peek() == Some(b'-') {
            self.i += 1;
        }
        let int_start = self.i;
        if !digits(self) {
            return Err(self.err("expected digits"));
        }
        if self.b[int_start] == b'0' && self.i - int_start > 1 {
            return Err(self.err("leading zero"));
        }
        let mut integer = true;
        if self.peek() == Some(b'.') {
            self.i += 1;
            integer = false;
            if !digits(self) {
                return Err(self.err("expected digits after `.`"));
            }
        }
        if matches!(self.peek(), Some(b'e' | b'E')) {
            self.i += 1;
            integer = false;
            if matches!(self.peek(), Some(b'+' | b'-')) {
                self.i += 1;
            }
            if !digits(self) {
                return Err(self.err("expected exponent digits"));
            }
        }
        // Only ASCII digits, signs, `.` and `e` were consumed.
        let text = std::str::from_utf8(&self.b[start..self.i]).map_err(|_| self.err("bad number"))?;
        if integer {
            if let Ok(u) = text.parse::<u64>() {
                return Ok(Value::Number(u.into()));
            }
            if let Ok(i) = text.parse::<i64>() {
                return Ok(Value::Number(i.into()));
            }
        }
        let f: f64 = text.parse().map_err(|_| self.err("bad number"))?;
        Number::from_f64(f)
            .map(Value::Number)
            .ok_or_else(|| format!("number out of range at byte {start}"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn floats_read_back_bit_for_bit() {
        // 17 significant digits: where a parse through a u64 mantissa and a power of ten can be
        // one ulp off.
        let mut x = 0.1f64;
        for i in 0..20_000 {
            x = (x * 1.000_013_7 + i as f64 * 1e-7).fract() + (i % 97) as f64;
            let text = serde_json::to_string(&serde_json::json!({ "t": [x, -x / 3.0, x * 1e-9] })).unwrap();
            let v = parse_exact(text.as_bytes()).unwrap();
            let back: Vec<f64> = serde_json::from_value(v["t"].clone()).unwrap();
            assert_eq!(back, [x, -x / 3.0, x * 1e-9], "{text}");
        }
    }

    #[test]
    fn same_values_as_serde_json_otherwise() {
        let text = r#" {"a": [1, -2, 18446744073709551615, 1.5e3, 0.25, true, false, null, "x\"\u00e9\n"],
                        "b": {}, "c": [], "d": -9223372036854775808, "e": 1e400000000000} "#;
        let ours = parse_exact(text.as_bytes());
        assert!(ours.is_err(), "1e400000000000 is out of range");
        let text = text.replace("1e400000000000", "123456789012345678901234567890");
        assert_eq!(
            parse_exact(text.as_bytes()).unwrap(),
            serde_json::from_str::<Value>(&text).unwrap()
        );
        for bad in [
            "",
            "{",
            "[1,]",
            "{\"a\" 1}",
            "01",
            "1.",
            "-",
            "\"abc",
            "tru",
            "[1] x",
            "{\"a\":1,}",
            "\"\\",
        ] {
            assert!(parse_exact(bad.as_bytes()).is_err(), "{bad}");
        }
        let deep = "[".repeat(100_000);
        assert!(parse_exact(deep.as_bytes()).is_err());
    }
}
