//! Who is calling: the owner of the jobs a request makes and may see, and the API keys that
//! say so.
//!
//! `keys` reads the keys file (`name:sha256-hex-of-key` lines) and verifies a presented key in
//! constant time; the HTTP side (the middleware that asks for `Authorization: Bearer KEY`, the
//! `Owner` extractor) is `crate::api::auth`.

mod keys;

use std::fmt;
use std::net::SocketAddr;

pub use keys::{new_key, valid_name, ApiKeys, KeysError, NewKey, KEY_PREFIX};

/// The name of the API key a request carries, or the anonymous owner when the service runs
/// without keys. Jobs belong to their owner: another owner never sees them.
#[derive(Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Owner(String);

impl Owner {
    /// The owner of every job when the service runs without API keys.
    pub fn anonymous() -> Owner {
        Owner(String::new())
    }

    pub fn named(name: impl Into<String>) -> Owner {
        Owner(name.into())
    }

    pub fn as_str(&self) -> &str {
        &self.0
    }
}

impl fmt::Display for Owner {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.0.is_empty() {
            f.write_str("(anonymous)")
        } else {
            f.write_str(&self.0)
        }
    }
}

/// The start-up warning for a service anyone who reaches it may use: no keys, and an address
/// other machines can reach. `None` when keys are configured or the address is loopback.
pub fn open_warning(keys: Option<&ApiKeys>, addr: SocketAddr) -> Option<String> {
    if keys.is_some() || addr.ip().to_canonical().is_loopback() {
        return None;
    }
    Some(format!(
        "no API keys are configured (--api-keys-file / MTSP_API_KEYS_FILE) and the service \
         listens on {addr}, which is not loopback: anyone who reaches it can submit, read and \
         delete jobs"
    ))
}

/// Says at start who may call: how many keys there are, or `open_warning`'s warning when the
/// service is open to the network. `mtsp serve` calls it once, after binding.
pub fn log_access(keys: Option<&ApiKeys>, addr: SocketAddr) {
    if let Some(keys) = keys {
        tracing::info!(keys = keys.len(), "API keys required on /v1");
    } else if let Some(warning) = open_warning(keys, addr) {
        tracing::warn!(%addr, "{warning}");
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_open_service_on_a_reachable_address_is_warned_about_and_nothing_else_is() {
        let keys = ApiKeys::parse(&format!("ci:{}", "ab".repeat(32)), "keys").unwrap();
        let any: SocketAddr = "0.0.0.0:8080".parse().unwrap();
        let lan: SocketAddr = "192.168.1.5:8080".parse().unwrap();
        let any6: SocketAddr = "[::]:8080".parse().unwrap();
        for addr in [any, lan, any6] {
            let w = open_warning(None, addr).expect("a warning");
            assert!(w.contains(&addr.to_string()), "{w}");
            assert!(w.contains("MTSP_API_KEYS_FILE"), "{w}");
            assert_eq!(open_warning(Some(&keys), addr), None);
        }
        for loopback in ["127.0.0.1:8080", "[::1]:8080", "[::ffff:127.0.0.1]:8080"] {
            let addr: SocketAddr = loopback.parse().unwrap();
            assert_eq!(open_warning(None, addr), None, "{loopback}");
        }
    }

    #[test]
    fn the_anonymous_owner_is_shown_as_such_and_differs_from_every_named_one() {
        assert_eq!(Owner::anonymous().to_string(), "(anonymous)");
        assert_eq!(Owner::named("ci").to_string(), "ci");
        assert_ne!(Owner::anonymous(), Owner::named("anonymous"));
    }
}
