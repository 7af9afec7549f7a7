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
    let mut buf = ryu::Buffer::new();
    let text = buf.format_finite(x); // "-109752061473323.62", "1e16", "1e-7", "0.0", "-0.0"
    let (negative, body) = match text.strip_prefix('-') {
        Some(rest) => (true, rest),
        None => (false, text),
    };
    let (mantissa, exponent) = body.split_once('e').unwrap_or((body, "0"));
    let exponent: i32 = exponent.parse().unwrap_or(0);
    let (int, frac) = mantissa.split_once('.').unwrap_or((mantissa, ""));
    // the digits without leading or trailing zeros, and Python's decpt: value = 0.d1d2… × 10^decpt
    let all = format!("{int}{frac}");
    let leading = all.len() - all.trim_start_matches('0').len();
    let digits = all.trim_start_matches('0').trim_end_matches('0');
    let (digits, decpt) = if digits.is_empty() {
        ("0", 1)
    } else {
        (digits, int.len() as i32 + exponent - leading as i32)
    };
    let n = digits.len() as i32;
    let mut out = String::with_capacity(digits.len() + 8);
    if negative {
        out.push('-');
    }
    if decpt <= -4 || decpt > 16 {
        let e = decpt - 1;
        out.push_str(&digits[..1]);
        if n > 1 {
            out.push('.');
            out.push_str(&digits[1..]);
        }
        out.push_str(&format!("e{}{:02}", if e < 0 { '-' } else { '+' }, e.abs()));
    } else if decpt <= 0 {
        out.push_str("0.");
        out.push_str(&"0".repeat((-decpt) as usize));
        out.push_str(digits);
    } else if decpt >= n {
        out.push_str(digits);
        out.push_str(&"0".repeat((decpt - n) as usize));
        out.push_str(".0");
    } else {
        let (int, frac) = digits.split_at(decpt as usize);
        out.push_str(int);
        out.push('.');
        out.push_str(frac);
    }
    out
}

/// serde_json's compact output with floats written by [`python_float_repr`].
struct PythonFloats;

impl serde_json::ser::Formatter for PythonFloats {
    fn write_f64<W: ?Sized + std::io::Write>(
        &mut self,
        w: &mut W,
        value: f64,
    ) -> std::io::Result<()> {
        w.write_all(python_float_repr(value).as_bytes())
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
    obj.remove("fingerprint");
    let mut v = serde_json::Value::Object(obj);
    let hash = sha256_hex(&python_canonical_json(&v));
    if let serde_json::Value::Object(o) = &mut v {
        o.insert("fingerprint".into(), serde_json::Value::String(hash));
    }
    let line = python_canonical_json(&v);
    (v, line)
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
