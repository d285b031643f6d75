//! Shareable scenarios: a whole scenario, as its TOML text, carried in a page link.
//!
//! A link looks like `https://host/quadsim/?s=v1.<base64url>` (the parameter may also sit in the
//! fragment, `#s=...`). The value is a version prefix (`v1.`) followed by the scenario's UTF-8 TOML
//! text in unpadded base64url (RFC 4648 §5), so it needs no percent-encoding in a URL.
//!
//! Everything here reads text that comes from outside (a pasted link, the browser's address bar):
//! nothing panics, every failure is a [`ShareError`] that says what is wrong, and the sizes are
//! bounded before any work is done. Native and wasm builds use the same code, so
//! `quadsim run --url '<link>'` decodes exactly the TOML the page decodes. The base64url codec is
//! the `base64` crate's and percent-decoding the `percent-encoding` crate's; this module adds the
//! link's rules around them (size bounds, the version prefix, which escapes are allowed, errors
//! that say where the text is wrong), and [`scenario_from_url`] the scenario parsing both use.

use base64::Engine as _;
use base64::engine::general_purpose::URL_SAFE_NO_PAD;
use thiserror::Error;

use crate::scenario::{Scenario, ScenarioError};

/// The page native "Copy link" points at: the browser demo served locally as its README says
/// (`python3 -m http.server -d dist/web 8000`). In the browser the page's own URL is used.
pub const LOCAL_PAGE_URL: &str = "http://localhost:8000/";
/// Name of the URL parameter that carries the scenario.
pub const SCENARIO_PARAM: &str = "s";
/// Version prefix of the current encoding (raw UTF-8 TOML, base64url without padding).
pub const VERSION_PREFIX: &str = "v1.";
/// Largest scenario TOML text that may be shared, bytes.
pub const MAX_SCENARIO_BYTES: usize = 32 * 1024;
/// Largest parameter value accepted, characters (the base64 of [`MAX_SCENARIO_BYTES`] plus the
/// prefix and some slack for percent-escapes).
pub const MAX_PARAM_CHARS: usize = MAX_SCENARIO_BYTES / 3 * 4 + 64;
/// Largest whole link accepted, bytes: checked before anything else is looked at.
pub const MAX_URL_BYTES: usize = 3 * MAX_PARAM_CHARS + 4096;

/// Why a shared scenario could not be read from a link.
#[derive(Clone, Debug, PartialEq, Eq, Error)]
pub enum ShareError {
    /// The link or the parameter is longer than allowed.
    #[error("the shared scenario is too long ({len} bytes; at most {max} are accepted)")]
    TooLong { len: usize, max: usize },
    /// The parameter is present but empty.
    #[error("the scenario parameter `{SCENARIO_PARAM}` is empty")]
    Empty,
    /// The parameter appears more than once, so which one is meant is unclear.
    #[error("the scenario parameter `{SCENARIO_PARAM}` appears more than once in the link")]
    Duplicate,
    /// A `%` escape in the link is not followed by two hex digits or does not decode to ASCII.
    #[error("bad percent-escape at character {position} of the scenario parameter")]
    BadPercentEscape { position: usize },
    /// The value does not start with a known version prefix.
    #[error(
        "unsupported scenario link version {found:?} (this build reads `{VERSION_PREFIX}` links)"
    )]
    UnsupportedVersion { found: String },
    /// A character outside the base64url alphabet, or a length no base64 text can have.
    #[error("the scenario parameter is not valid base64url: {reason}")]
    BadBase64 { reason: String },
    /// The decoded bytes are not UTF-8 text.
    #[error("the shared scenario is not UTF-8 text (invalid byte at offset {valid_up_to})")]
    NotUtf8 { valid_up_to: usize },
}

/// Why a link's scenario cannot be used.
#[derive(Debug, Error)]
pub enum LinkError {
    /// The link's parameter is unreadable.
    #[error(transparent)]
    Link(#[from] ShareError),
    /// The parameter decodes, but not to a valid scenario.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
}

/// The scenario a link carries (`Ok(None)`: none), parsed and validated; files it names resolve
/// against the built-in assets. The CLI (`quadsim run --url`) and the web app both use this, so
/// they run the very same scenario.
pub fn scenario_from_url(url: &str) -> Result<Option<Scenario>, LinkError> {
    let Some(toml) = scenario_param_from_url(url)? else {
        return Ok(None);
    };
    Ok(Some(Scenario::from_shared_toml(
        &toml,
        "the link's scenario",
    )?))
}

/// A share link to `page_url` for a scenario (its TOML from [`Scenario::to_toml_string`]).
pub fn link_for_scenario(page_url: &str, scenario: &Scenario) -> Result<String, LinkError> {
    Ok(scenario_link(page_url, &scenario.to_toml_string()?)?)
}

/// Encodes a scenario's TOML text as the value of the [`SCENARIO_PARAM`] parameter.
///
/// Fails only when the text is longer than [`MAX_SCENARIO_BYTES`], so that every link this
/// function makes is one [`decode_scenario_param`] accepts.
pub fn encode_scenario_param(toml: &str) -> Result<String, ShareError> {
    if toml.len() > MAX_SCENARIO_BYTES {
        return Err(ShareError::TooLong {
            len: toml.len(),
            max: MAX_SCENARIO_BYTES,
        });
    }
    let mut out = String::with_capacity(VERSION_PREFIX.len() + toml.len().div_ceil(3) * 4);
    out.push_str(VERSION_PREFIX);
    URL_SAFE_NO_PAD.encode_string(toml.as_bytes(), &mut out);
    Ok(out)
}

/// Decodes a [`SCENARIO_PARAM`] value (already percent-decoded) back into the scenario's TOML text.
pub fn decode_scenario_param(value: &str) -> Result<String, ShareError> {
    if value.len() > MAX_PARAM_CHARS {
        return Err(ShareError::TooLong {
            len: value.len(),
            max: MAX_PARAM_CHARS,
        });
    }
    if value.is_empty() {
        return Err(ShareError::Empty);
    }
    let Some(payload) = value.strip_prefix(VERSION_PREFIX) else {
        return Err(ShareError::UnsupportedVersion {
            found: version_of(value),
        });
    };
    let bytes = base64url_decode(payload)?;
    if bytes.len() > MAX_SCENARIO_BYTES {
        return Err(ShareError::TooLong {
            len: bytes.len(),
            max: MAX_SCENARIO_BYTES,
        });
    }
    String::from_utf8(bytes).map_err(|e| ShareError::NotUtf8 {
        valid_up_to: e.utf8_error().valid_up_to(),
    })
}

/// Extracts and decodes the shared scenario from a full link (or just its `?query` / `#fragment`).
///
/// Returns `Ok(None)` when the link carries no scenario parameter (open the default scenario),
/// `Ok(Some(toml))` with the scenario's TOML text, or the reason the parameter is unusable.
/// The parameter is looked for in the query first, then in the fragment.
pub fn scenario_param_from_url(url: &str) -> Result<Option<String>, ShareError> {
    if url.len() > MAX_URL_BYTES {
        return Err(ShareError::TooLong {
            len: url.len(),
            max: MAX_URL_BYTES,
        });
    }
    let (query, fragment) = split_query_fragment(url);
    let mut found: Option<&str> = None;
    for part in [query, fragment].into_iter().flatten() {
        for value in param_values(part, SCENARIO_PARAM) {
            if found.is_some() {
                return Err(ShareError::Duplicate);
            }
            found = Some(value);
        }
    }
    match found {
        None => Ok(None),
        Some(raw) => {
            let value = percent_decode(raw)?;
            decode_scenario_param(&value).map(Some)
        }
    }
}

/// Whether the link's query or fragment has the flag `name` (`?webgl`, `?webgl=1`, `&webgl`).
pub fn url_has_flag(url: &str, name: &str) -> bool {
    if url.len() > MAX_URL_BYTES {
        return false;
    }
    let (query, fragment) = split_query_fragment(url);
    [query, fragment].into_iter().flatten().any(|part| {
        part.split('&')
            .any(|pair| pair.split('=').next() == Some(name))
    })
}

/// The link that opens `toml` as the scenario: `page_url` without its old scenario parameter and
/// fragment, with the other query parameters kept (`?webgl`, say) and `s=v1.<...>` appended.
pub fn scenario_link(page_url: &str, toml: &str) -> Result<String, ShareError> {
    let value = encode_scenario_param(toml)?;
    let without_fragment = page_url.split('#').next().unwrap_or_default();
    let (base, query) = match without_fragment.split_once('?') {
        Some((base, query)) => (base, query),
        None => (without_fragment, ""),
    };
    let mut link = String::with_capacity(base.len() + query.len() + value.len() + 4);
    link.push_str(base);
    link.push('?');
    for pair in query.split('&') {
        if pair.is_empty() || pair.split('=').next() == Some(SCENARIO_PARAM) {
            continue;
        }
        link.push_str(pair);
        link.push('&');
    }
    link.push_str(SCENARIO_PARAM);
    link.push('=');
    link.push_str(&value);
    Ok(link)
}

/// The query (without `?`) and the fragment (without `#`) of a link, where present. A text that
/// has neither is read as a bare query (`s=v1....`), so a parameter can be pasted on its own.
fn split_query_fragment(url: &str) -> (Option<&str>, Option<&str>) {
    let (before_fragment, fragment) = match url.split_once('#') {
        Some((before, fragment)) => (before, Some(fragment)),
        None => (url, None),
    };
    let query = match before_fragment.split_once('?') {
        Some((_, query)) => Some(query),
        None if fragment.is_none() && !before_fragment.contains('/') => Some(before_fragment),
        None => None,
    };
    (query, fragment)
}

/// The raw (not yet percent-decoded) values of parameter `name` in `a=1&b=2` text.
fn param_values<'a>(part: &'a str, name: &'a str) -> impl Iterator<Item = &'a str> + 'a {
    part.split('&')
        .filter_map(move |pair| match pair.split_once('=') {
            Some((key, value)) if key == name => Some(value),
            None if pair == name => Some(""),
            _ => None,
        })
}

/// Percent-decodes a parameter value. Only ASCII escapes are meaningful in base64url text, so an
/// escape that is cut short, not hex, or above `%7F` is refused with its position (the
/// `percent-encoding` crate itself passes such text through unchanged). `+` is a space in form
/// encoding, and a space is no base64url character, so it is kept for the base64 decoder to reject.
fn percent_decode(raw: &str) -> Result<String, ShareError> {
    if raw.len() > MAX_PARAM_CHARS * 3 {
        return Err(ShareError::TooLong {
            len: raw.len(),
            max: MAX_PARAM_CHARS * 3,
        });
    }
    for (position, _) in raw.match_indices('%') {
        // Two hex digits (checked first: `from_str_radix` would also take a sign) of an ASCII byte.
        let ascii_escape = raw.get(position + 1..position + 3).is_some_and(|hex| {
            hex.bytes().all(|b| b.is_ascii_hexdigit())
                && u8::from_str_radix(hex, 16).is_ok_and(|byte| byte.is_ascii())
        });
        if !ascii_escape {
            return Err(ShareError::BadPercentEscape { position });
        }
    }
    // Every escape is ASCII and the rest is the (UTF-8) input itself, so the result is UTF-8.
    percent_encoding::percent_decode_str(raw)
        .decode_utf8()
        .map(std::borrow::Cow::into_owned)
        .map_err(|e| ShareError::BadPercentEscape {
            position: e.valid_up_to(),
        })
}

/// What to name as the version of a value without a known prefix: its text up to the first `.`,
/// cut short and made printable, so that a hostile value is never echoed whole.
fn version_of(value: &str) -> String {
    let head = value.split('.').next().unwrap_or_default();
    let mut shown: String = head
        .chars()
        .take(12)
        .flat_map(char::escape_default)
        .collect();
    if head.chars().count() > 12 || !value.contains('.') {
        shown.push('…');
    }
    shown
}

/// Decodes unpadded base64url; up to two trailing `=` (padding some encoders add) are tolerated,
/// anything else the strict decoder refuses (foreign characters, impossible lengths, non-zero
/// trailing bits: two texts never decode to the same bytes) is a [`ShareError::BadBase64`] that
/// says where.
fn base64url_decode(text: &str) -> Result<Vec<u8>, ShareError> {
    let trimmed = text.trim_end_matches('=');
    if text.len() - trimmed.len() > 2 {
        return Err(ShareError::BadBase64 {
            reason: "too much `=` padding".into(),
        });
    }
    URL_SAFE_NO_PAD.decode(trimmed).map_err(|e| {
        let reason = match e {
            base64::DecodeError::InvalidByte(position, _) => {
                let shown: String = trimmed
                    .get(position..)
                    .and_then(|rest| rest.chars().next())
                    .map_or_else(String::new, |ch| ch.escape_default().collect());
                format!("character '{shown}' at position {position}")
            }
            base64::DecodeError::InvalidLength(_) => format!(
                "{} characters is no valid length (the link may be cut short)",
                trimmed.len()
            ),
            base64::DecodeError::InvalidLastSymbol(..) => {
                "non-zero trailing bits (the link may be cut short)".into()
            }
            base64::DecodeError::InvalidPadding => "misplaced `=` padding".into(),
        };
        ShareError::BadBase64 { reason }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const SAMPLE: &str =
        "name = \"circle\"\nduration = 20.0\n\n[reference]\nkind = \"circle\"\nradius = 1.5\n";

    #[test]
    fn round_trips_through_a_link() {
        let link = scenario_link("https://example.org/quadsim/index.html?webgl#x", SAMPLE).unwrap();
        assert!(link.starts_with("https://example.org/quadsim/index.html?webgl&s=v1."));
        assert_eq!(
            scenario_param_from_url(&link).unwrap().as_deref(),
            Some(SAMPLE)
        );
        assert!(url_has_flag(&link, "webgl"));
        assert!(!url_has_flag(&link, "web"));
    }

    #[test]
    fn encoding_is_url_safe() {
        let all_bytes: String = (0u8..128).map(char::from).collect::<String>() + "äöü✈️🚁";
        let value = encode_scenario_param(&all_bytes).unwrap();
        assert!(
            value
                .bytes()
                .all(|b| b.is_ascii_alphanumeric() || b"-_.".contains(&b)),
            "{value}"
        );
        assert_eq!(decode_scenario_param(&value).unwrap(), all_bytes);
    }

    #[test]
    fn base64_matches_rfc4648_vectors() {
        for (plain, coded) in [
            ("", ""),
            ("f", "Zg"),
            ("fo", "Zm8"),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg"),
            ("fooba", "Zm9vYmE"),
            ("foobar", "Zm9vYmFy"),
        ] {
            assert_eq!(URL_SAFE_NO_PAD.encode(plain), coded);
            assert_eq!(base64url_decode(coded).unwrap(), plain.as_bytes());
        }
        assert_eq!(base64url_decode("Zm8=").unwrap(), b"fo");
        // 0xfb 0xff → "-_8" in base64url.
        assert_eq!(base64url_decode("-_8").unwrap(), [0xfb, 0xff]);
    }

    #[test]
    fn link_without_scenario_is_none() {
        for url in [
            "https://example.org/",
            "https://example.org/?webgl",
            "http://127.0.0.1:8000/#top",
            "",
            "?",
            "#",
            "?x=1&y",
        ] {
            assert_eq!(scenario_param_from_url(url), Ok(None), "{url:?}");
        }
    }

    #[test]
    fn finds_the_parameter_in_fragment_or_bare() {
        let value = encode_scenario_param(SAMPLE).unwrap();
        for url in [
            format!("https://h/#s={value}"),
            format!("https://h/?a=1#b=2&s={value}"),
            format!("s={value}"),
            format!("?s={value}"),
        ] {
            assert_eq!(
                scenario_param_from_url(&url).unwrap().as_deref(),
                Some(SAMPLE),
                "{url}"
            );
        }
    }

    #[test]
    fn percent_escapes_are_decoded() {
        let value = encode_scenario_param(SAMPLE)
            .unwrap()
            .replace('.', "%2E")
            .replace('-', "%2d");
        assert_eq!(
            scenario_param_from_url(&format!("https://h/?s={value}"))
                .unwrap()
                .as_deref(),
            Some(SAMPLE)
        );
        for bad in ["%", "%4", "%zz", "v1.%C3%A4", "abc%"] {
            assert!(
                matches!(
                    scenario_param_from_url(&format!("?s={bad}")),
                    Err(ShareError::BadPercentEscape { .. })
                ),
                "{bad}"
            );
        }
    }

    #[test]
    fn garbage_is_rejected_with_a_reason() {
        type Check = fn(&ShareError) -> bool;
        let cases: &[(&str, Check)] = &[
            ("?s=", |e| *e == ShareError::Empty),
            ("?s", |e| *e == ShareError::Empty),
            ("?s=hello", |e| {
                matches!(e, ShareError::UnsupportedVersion { .. })
            }),
            (
                "?s=v2.Zm9v",
                |e| matches!(e, ShareError::UnsupportedVersion { found } if found == "v2"),
            ),
            ("?s=v1.Zm9v!!", |e| {
                matches!(e, ShareError::BadBase64 { .. })
            }),
            ("?s=v1.Zm9v+YQ", |e| {
                matches!(e, ShareError::BadBase64 { .. })
            }),
            ("?s=v1.Zm9v/YQ", |e| {
                matches!(e, ShareError::BadBase64 { .. })
            }),
            ("?s=v1.Zm9vä", |e| {
                matches!(e, ShareError::BadBase64 { .. })
            }),
            ("?s=v1.Z", |e| matches!(e, ShareError::BadBase64 { .. })),
            ("?s=v1.Zm9===", |e| {
                matches!(e, ShareError::BadBase64 { .. })
            }),
            ("?s=v1.Zh", |e| matches!(e, ShareError::BadBase64 { .. })),
            ("?s=v1.__8", |e| {
                matches!(e, ShareError::NotUtf8 { valid_up_to: 0 })
            }),
            ("?s=v1.Zm9v&s=v1.Zm9v", |e| *e == ShareError::Duplicate),
            ("?s=v1.Zm9v#s=v1.Zm9v", |e| *e == ShareError::Duplicate),
        ];
        for (url, expected) in cases {
            let err = scenario_param_from_url(url).expect_err(url);
            assert!(expected(&err), "{url}: {err:?}");
            assert!(!err.to_string().is_empty());
        }
    }

    #[test]
    fn truncated_links_fail_or_decode_a_prefix() {
        let link = scenario_link("https://h/", SAMPLE).unwrap();
        for cut in 0..link.len() {
            // Every cut either errs or decodes to a prefix of the text: it never panics.
            if let Ok(Some(text)) = scenario_param_from_url(&link[..cut]) {
                assert!(SAMPLE.starts_with(&text), "cut at {cut}");
            }
        }
        let unicode = "name = \"ünïcödé ✈\"\n";
        let value = encode_scenario_param(unicode).unwrap();
        for cut in VERSION_PREFIX.len()..value.len() {
            match decode_scenario_param(&value[..cut]) {
                Ok(text) => assert!(unicode.starts_with(&text)),
                Err(ShareError::BadBase64 { .. } | ShareError::NotUtf8 { .. }) => {}
                Err(other) => panic!("cut at {cut}: {other:?}"),
            }
        }
    }

    #[test]
    fn huge_input_is_refused_before_work() {
        let huge = format!("https://h/?s=v1.{}", "A".repeat(10 * 1024 * 1024));
        assert!(matches!(
            scenario_param_from_url(&huge),
            Err(ShareError::TooLong { .. })
        ));
        let long_param = format!("?s=v1.{}", "A".repeat(MAX_PARAM_CHARS));
        assert!(matches!(
            scenario_param_from_url(&long_param),
            Err(ShareError::TooLong { .. })
        ));
        let big_scenario = "#".repeat(MAX_SCENARIO_BYTES + 1);
        assert!(matches!(
            encode_scenario_param(&big_scenario),
            Err(ShareError::TooLong { .. })
        ));
        let biggest = "#".repeat(MAX_SCENARIO_BYTES);
        let link = scenario_link("https://h/", &biggest).unwrap();
        assert_eq!(
            scenario_param_from_url(&link).unwrap().as_deref(),
            Some(biggest.as_str())
        );
        assert!(!url_has_flag(&huge, "webgl"));
    }

    #[test]
    fn hostile_text_is_not_echoed_whole() {
        let hostile = format!("?s=<script>{}</script>", "x".repeat(5000));
        let message = scenario_param_from_url(&hostile).unwrap_err().to_string();
        assert!(message.len() < 200, "{message}");
        let unicode = "?s=🚁🚁🚁.abc";
        assert!(matches!(
            scenario_param_from_url(unicode),
            Err(ShareError::UnsupportedVersion { .. })
        ));
    }

    #[test]
    fn scenario_link_replaces_an_old_scenario() {
        let first = scenario_link("https://h/p?webgl", "a = 1").unwrap();
        let second = scenario_link(&first, "b = 2").unwrap();
        assert_eq!(second.matches("s=").count(), 1, "{second}");
        assert_eq!(
            scenario_param_from_url(&second).unwrap().as_deref(),
            Some("b = 2")
        );
        assert!(second.starts_with("https://h/p?webgl&s="));
    }
}
