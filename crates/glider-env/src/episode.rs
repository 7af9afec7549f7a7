//! The episode record: the one description of an episode that every consumer reads (the
//! leaderboard, training evaluation, publishing). It is built the same way for every kind of
//! entry — the native reference rollout, the batch core's final record for Python-driven
//! policies, the native MLP rollout, a single env — from the env itself, by
//! [`EpisodeRecord::from_env`].

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use crate::cost::EpisodeCost;
use crate::dynamics::{Q, THETA, U, W, X, Z};
use crate::env::{GliderEnv, Status, World};
use crate::error::{GliderError, Result};
use crate::metrics::EpisodeMetrics;

/// The state at the episode's end (the last finite state after a non-finite termination).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FinalState {
    pub x: f64,
    pub z: f64,
    pub theta: f64,
    pub q: f64,
    pub u: f64,
    pub w: f64,
}

/// One episode. `cost.total` is J; under the default reward `episode_return == −cost.total`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpisodeRecord {
    pub seed: u64,
    pub steps: u64,
    pub sim_time_s: f64,
    pub terminated: bool,
    pub truncated: bool,
    /// The termination reason (`Termination::as_str`), or None.
    pub termination: Option<String>,
    pub episode_return: f64,
    /// The control metrics (None if the env ran without them).
    pub metrics: Option<EpisodeMetrics>,
    pub cost: EpisodeCost,
    pub final_state: FinalState,
    pub world: World,
    /// SHA-256 (hex) of [`canonical_json`] of `world`.
    pub world_sha256: String,
}

/// The canonical JSON of a serialisable value: serde_json's compact output with the keys of
/// every object sorted (through `serde_json::Value`, whose maps are ordered by key).
pub fn canonical_json<T: Serialize>(value: &T) -> Result<String> {
    let v = serde_json::to_value(value).map_err(|e| GliderError::Json {
        what: "canonical JSON".into(),
        message: e.to_string(),
    })?;
    Ok(v.to_string())
}

/// SHA-256 (lower-case hex) of a string's UTF-8 bytes.
pub fn sha256_hex(text: &str) -> String {
    let digest = Sha256::digest(text.as_bytes());
    digest.iter().map(|b| format!("{b:02x}")).collect()
}

/// SHA-256 of a world's canonical JSON.
pub fn world_sha256(world: &World) -> Result<String> {
    Ok(sha256_hex(&canonical_json(world)?))
}

/// A float as Python's `repr` writes it (and so `json.dumps`): the shortest digits that read
/// back as the same `f64`, the closest to it, an exact tie to the even digit (what `ryu`
/// gives, as Python's `repr` does; Rust's own `{:e}` rounds such a tie up), laid out in fixed
/// notation when the decimal exponent `e` (value = d.ddd × 10^e) is in −4 ≤ e < 16, else as
/// `d.ddde±XX` with at least two exponent digits; an integral value in fixed notation ends in
/// `.0`. `x` must be finite (JSON has no other numbers).
pub fn python_float_repr(x: f64) -> String {
    let mut out = Vec::with_capacity(32);
    write_python_float(&mut out, x).expect("writing into memory cannot fail");
    String::from_utf8(out).expect("ASCII")
}

/// [`python_float_repr`] written into `w`, without allocating (the records' floats are
/// written this way, several hundred per record).
fn write_python_float<W: ?Sized + std::io::Write>(w: &mut W, x: f64) -> std::io::Result<()> {
    let mut buf = ryu::Buffer::new();
    let text = buf.format_finite(x).as_bytes(); // "-109752061473323.62", "1e16", "1e-7", "0.0"
    let (negative, body) = match text.split_first() {
        Some((b'-', rest)) => (true, rest),
        _ => (false, text),
    };
    let (mantissa, exponent) = match body.iter().position(|&c| c == b'e') {
        Some(k) => (&body[..k], &body[k + 1..]),
        None => (body, &b""[..]),
    };
    let exponent = match exponent.split_first() {
        Some((b'-', digits)) => -ascii_int(digits),
        _ => ascii_int(exponent),
    };
    let (int, frac) = match mantissa.iter().position(|&c| c == b'.') {
        Some(k) => (&mantissa[..k], &mantissa[k + 1..]),
        None => (mantissa, &b""[..]),
    };
    // the digits without leading or trailing zeros, and Python's decpt: value = 0.d1d2… × 10^decpt
    let mut all = [0u8; 32];
    all[..int.len()].copy_from_slice(int);
    all[int.len()..int.len() + frac.len()].copy_from_slice(frac);
    let all = &all[..int.len() + frac.len()];
    let leading = all.iter().take_while(|&&c| c == b'0').count();
    let trailing = all[leading..]
        .iter()
        .rev()
        .take_while(|&&c| c == b'0')
        .count();
    let digits = &all[leading..all.len() - trailing];
    let (digits, decpt) = if digits.is_empty() {
        (&b"0"[..], 1)
    } else {
        (digits, int.len() as i32 + exponent - leading as i32)
    };
    let n = digits.len() as i32;
    // at most 17 digits, 16 zeros, a sign, a point and ".0" or an exponent
    let mut out = [0u8; 48];
    let mut len = 0;
    let mut put = |bytes: &[u8]| {
        out[len..len + bytes.len()].copy_from_slice(bytes);
        len += bytes.len();
    };
    if negative {
        put(b"-");
    }
    if decpt <= -4 || decpt > 16 {
        let e = decpt - 1;
        put(&digits[..1]);
        if n > 1 {
            put(b".");
            put(&digits[1..]);
        }
        let a = e.unsigned_abs();
        put(if e < 0 { b"e-" } else { b"e+" });
        if a >= 100 {
            put(&[b'0' + (a / 100) as u8]);
        }
        put(&[b'0' + (a / 10 % 10) as u8, b'0' + (a % 10) as u8]);
    } else if decpt <= 0 {
        put(b"0.");
        put(&b"000"[..(-decpt) as usize]);
        put(digits);
    } else if decpt >= n {
        put(digits);
        put(&b"0000000000000000"[..(decpt - n) as usize]);
        put(b".0");
    } else {
        let (int, frac) = digits.split_at(decpt as usize);
        put(int);
        put(b".");
        put(frac);
    }
    w.write_all(&out[..len])
}

/// The value of a short run of ASCII digits (a float's decimal exponent).
fn ascii_int(digits: &[u8]) -> i32 {
    digits
        .iter()
        .fold(0, |v, &c| v * 10 + i32::from(c.wrapping_sub(b'0')))
}

/// serde_json's compact output with floats written by [`python_float_repr`].
struct PythonFloats;

impl serde_json::ser::Formatter for PythonFloats {
    fn write_f64<W: ?Sized + std::io::Write>(
        &mut self,
        w: &mut W,
        value: f64,
    ) -> std::io::Result<()> {
        write_python_float(w, value)
    }
}

/// The bytes of Python's `json.dumps(v, sort_keys=True, separators=(",", ":"),
/// ensure_ascii=False)` for the value `v` parsed from this JSON (the leaderboard's canonical
/// form, `glider_gym.suites.canonical_json`): keys sorted (serde_json's maps are ordered by
/// key, and UTF-8 byte order is code-point order), no spaces, strings escaped as Python does
/// (`\"`, `\\`, `\n`, `\r`, `\t`, `\b`, `\f`, other control characters as lower-case
/// `\u00XX`, the rest as is), integers as integers and floats as [`python_float_repr`].
pub fn python_canonical_json(value: &serde_json::Value) -> String {
    let mut buf = Vec::with_capacity(4096);
    let mut ser = serde_json::Serializer::with_formatter(&mut buf, PythonFloats);
    // writing a `Value` into memory cannot fail
    value.serialize(&mut ser).expect("a JSON value serialises");
    String::from_utf8(buf).expect("serde_json writes UTF-8")
}

/// `obj` with `"fingerprint"` set to the SHA-256 of [`python_canonical_json`] of the rest of
/// it (any `"fingerprint"` it had is left out of the hash and replaced), and that object's
/// canonical JSON: a leaderboard record's line (`glider_gym.leaderboard.run.fingerprint`).
pub fn fingerprinted_line(obj: serde_json::Map<String, serde_json::Value>) -> String {
    fingerprinted(obj).1
}

/// [`fingerprinted_line`] with the object it prints (`"fingerprint"` set).
pub fn fingerprinted(
    mut obj: serde_json::Map<String, serde_json::Value>,
) -> (serde_json::Value, String) {
    const KEY: &str = "fingerprint";
    obj.remove(KEY);
    // The canonical JSON is written once: its members before and after the place of
    // "fingerprint" in key order are hashed together as the object without it, then the
    // member goes between them.
    let members = |after: bool| -> Vec<u8> {
        let mut buf = Vec::with_capacity(4096);
        for (k, v) in obj.iter().filter(|(k, _)| (k.as_str() > KEY) == after) {
            if !buf.is_empty() {
                buf.push(b',');
            }
            let mut ser = serde_json::Serializer::with_formatter(&mut buf, PythonFloats);
            // writing a `Value` into memory cannot fail
            k.serialize(&mut ser).expect("a JSON key serialises");
            ser.into_inner().push(b':');
            let mut ser = serde_json::Serializer::with_formatter(&mut buf, PythonFloats);
            v.serialize(&mut ser).expect("a JSON value serialises");
        }
        buf
    };
    let (before, after) = (members(false), members(true));
    let glue = |a: &[u8], middle: &[u8], b: &[u8]| -> Vec<u8> {
        let mut out = Vec::with_capacity(a.len() + middle.len() + b.len() + 4);
        out.push(b'{');
        for part in [a, middle, b].into_iter().filter(|p| !p.is_empty()) {
            if out.len() > 1 {
                out.push(b',');
            }
            out.extend_from_slice(part);
        }
        out.push(b'}');
        out
    };
    let rest = glue(&before, b"", &after);
    let hash = sha256_hex(std::str::from_utf8(&rest).expect("serde_json writes UTF-8"));
    let member = format!("\"{KEY}\":\"{hash}\"");
    let line = String::from_utf8(glue(&before, member.as_bytes(), &after))
        .expect("serde_json writes UTF-8");
    obj.insert(KEY.into(), serde_json::Value::String(hash));
    (serde_json::Value::Object(obj), line)
}

impl EpisodeRecord {
    /// The record of `env`'s current (or just finished) episode. `time_limit_truncated`: the
    /// episode was cut by a time limit outside the env (a vector env's `max_episode_steps`);
    /// the env's own truncation at the scenario's end is read from the env.
    pub fn from_env(env: &GliderEnv, time_limit_truncated: bool) -> Result<Self> {
        let (terminated, own_truncation) = match env.status() {
            Status::Ended {
                terminated: Some(_),
            } => (true, false),
            Status::Ended { terminated: None } => (false, true),
            Status::Running | Status::NotReset => (false, false),
        };
        let y = env.state();
        let world = env.world().clone();
        Ok(EpisodeRecord {
            seed: world.seed,
            steps: env.steps(),
            sim_time_s: env.time(),
            terminated,
            truncated: own_truncation || time_limit_truncated,
            termination: env.termination().map(|(t, _)| t.as_str().to_string()),
            episode_return: env.episode_return(),
            metrics: env.episode_metrics(),
            cost: env.episode_cost(),
            final_state: FinalState {
                x: y[X],
                z: y[Z],
                theta: y[THETA],
                q: y[Q],
                u: y[U],
                w: y[W],
            },
            world_sha256: world_sha256(&world)?,
            world,
        })
    }

    /// The record as canonical JSON (what the binding returns).
    pub fn to_json(&self) -> Result<String> {
        canonical_json(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn sha256_known_answer() {
        // FIPS 180-2 example
        assert_eq!(
            sha256_hex("abc"),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
        );
    }

    #[test]
    fn canonical_json_sorts_keys() {
        let v = json!({"b": 1, "a": {"d": [1.5, null], "c": "x"}});
        assert_eq!(
            canonical_json(&v).unwrap(),
            r#"{"a":{"c":"x","d":[1.5,null]},"b":1}"#
        );
    }

    /// Python's `repr` of these floats (Python 3.11: `repr(x)` for each).
    #[test]
    fn floats_as_python_writes_them() {
        for (x, py) in [
            (0.0, "0.0"),
            (-0.0, "-0.0"),
            (1.0, "1.0"),
            (-2.5, "-2.5"),
            (600.0, "600.0"),
            (0.1, "0.1"),
            (0.0001, "0.0001"),
            (0.00012345, "0.00012345"),
            (1e-5, "1e-05"),
            (-1.5e-7, "-1.5e-07"),
            (1e15, "1000000000000000.0"),
            (1.2345e15, "1234500000000000.0"),
            (9999999999999998.0, "9999999999999998.0"),
            (1e16, "1e+16"),
            (1.5e16, "1.5e+16"),
            (1e100, "1e+100"),
            (1e-300, "1e-300"),
            (5e-324, "5e-324"),
            (f64::MAX, "1.7976931348623157e+308"),
            (2.3099999999999947, "2.3099999999999947"),
            (123456.789, "123456.789"),
            (1.0 / 3.0, "0.3333333333333333"),
            // exactly -109752061473323.625, halfway between ...62 and ...63: Python takes the
            // even digit
            (-109_752_061_473_323.62, "-109752061473323.62"),
            (0.000123, "0.000123"),
            (100.0, "100.0"),
            (1.25e-5, "1.25e-05"),
        ] {
            assert_eq!(python_float_repr(x), py, "{x:e}");
        }
    }

    #[test]
    fn python_canonical_json_sorts_keys_and_writes_python_floats() {
        let v: serde_json::Value =
            serde_json::from_str(r#"{"b": 1e16, "a": {"d": [1.5, null, 7], "c": "x\n\u0001é"}}"#)
                .unwrap();
        assert_eq!(
            python_canonical_json(&v),
            "{\"a\":{\"c\":\"x\\n\\u0001é\",\"d\":[1.5,null,7]},\"b\":1e+16}"
        );
    }

    #[test]
    fn fingerprinted_line_hashes_the_rest() {
        let obj = json!({"seed": 3, "fingerprint": "stale", "x": 0.5});
        let line = fingerprinted_line(obj.as_object().unwrap().clone());
        let want = sha256_hex(r#"{"seed":3,"x":0.5}"#);
        assert_eq!(
            line,
            format!(r#"{{"fingerprint":"{want}","seed":3,"x":0.5}}"#)
        );
    }

    #[test]
    fn record_of_a_single_env() {
        let mut e = GliderEnv::from_json(
            &json!({"scenario": "paper-case2", "model": {"surface": "terminate"}}),
        )
        .unwrap();
        e.set_metrics(true);
        e.reset(3);
        let o = e.step(&[-1.0]).unwrap(); // surfaces at once
        assert!(o.terminated);
        let r = EpisodeRecord::from_env(&e, false).unwrap();
        assert_eq!(
            (r.seed, r.steps, r.terminated, r.truncated),
            (3, 1, true, false)
        );
        assert_eq!(r.termination.as_deref(), Some("surfaced"));
        assert_eq!(r.episode_return, o.reward);
        assert_eq!(r.episode_return, -r.cost.total);
        assert_eq!(r.cost.lost_mission, 1000.0);
        assert!(r.metrics.as_ref().unwrap().terminated);
        assert_eq!(r.world_sha256, world_sha256(e.world()).unwrap());
        assert_eq!(r.world_sha256.len(), 64);
        let back: EpisodeRecord = serde_json::from_str(&r.to_json().unwrap()).unwrap();
        assert_eq!(back.to_json().unwrap(), r.to_json().unwrap());
        // another seed of a random scenario gives another world hash
        let mut e = GliderEnv::from_json(&json!({})).unwrap();
        e.reset(1);
        let a = EpisodeRecord::from_env(&e, false).unwrap();
        e.reset(2);
        let b = EpisodeRecord::from_env(&e, false).unwrap();
        assert_ne!(a.world_sha256, b.world_sha256);
        assert!(a.metrics.is_none());
    }
}
