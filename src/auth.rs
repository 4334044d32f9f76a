//! Who is calling: the owner of the jobs a request makes and may see.

use std::fmt;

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

/// A handler's caller: the owner an authentication layer put in the request, or the anonymous
/// one when the service runs without keys.
impl<S: Send + Sync> axum::extract::FromRequestParts<S> for Owner {
    type Rejection = std::convert::Infallible;

    async fn from_request_parts(
        parts: &mut axum::http::request::Parts,
        _: &S,
    ) -> Result<Owner, Self::Rejection> {
        Ok(parts
            .extensions
            .get::<Owner>()
            .cloned()
            .unwrap_or_else(Owner::anonymous))
    }
}
