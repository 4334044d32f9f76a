//! The API keys file and the check of a presented key.
//!
//! The file holds `name:sha256-hex-of-key` lines, `#` comments and blank lines, so it names
//! who may call without holding anything a reader of the file could call with. A presented
//! key is hashed and compared with every stored hash in constant time: how long a refusal
//! takes says nothing about how close the key came, nor which entry matched.

use std::fmt;
use std::path::Path;
use std::sync::Arc;

use sha2::{Digest, Sha256};
use subtle::{ConditionallySelectable, ConstantTimeEq};

use super::Owner;

/// What `mtsp keys new` puts before a key, so that a leaked key is recognisable (secret
/// scanners match on such prefixes) and cannot be mistaken for its hash.
pub const KEY_PREFIX: &str = "mtsp_";

/// The longest key name: names appear in logs and label jobs.
const MAX_NAME_LEN: usize = 64;

/// One line of the file.
struct Entry {
    owner: Owner,
    hash: [u8; 32],
    line: usize,
}

/// The keys the service accepts, read from the keys file. Cloning is cheap (the middleware's
/// state is cloned for every request).
#[derive(Clone)]
pub struct ApiKeys {
    entries: Arc<[Entry]>,
}

/// Names only: a hash in a debug print would be one more copy of it to guard.
impl fmt::Debug for ApiKeys {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_set()
            .entries(self.entries.iter().map(|e| e.owner.as_str()))
            .finish()
    }
}

/// Why a keys file was refused: the file, the line (1-based) when one is at fault, and what
/// is wrong with it.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{file}{}: {message}", line.map(|n| format!(" line {n}")).unwrap_or_default())]
pub struct KeysError {
    pub file: String,
    pub line: Option<usize>,
    pub message: String,
}

/// A key name is 1 to 64 of `A-Z a-z 0-9 . _ -`: it cannot hold the `:` that ends it, and it
/// is safe to print in a log line.
pub fn valid_name(name: &str) -> Result<(), String> {
    if name.is_empty() || name.len() > MAX_NAME_LEN {
        return Err(format!(
            "a key name is 1 to {MAX_NAME_LEN} characters, not {}",
            name.len()
        ));
    }
    match name
        .chars()
        .find(|c| !(c.is_ascii_alphanumeric() || matches!(c, '.' | '_' | '-')))
    {
        Some(c) => Err(format!(
            "a key name holds only letters, digits, '.', '_' and '-', not {c:?}"
        )),
        None => Ok(()),
    }
}

impl ApiKeys {
    /// Reads and parses the keys file at `path`.
    pub fn load(path: &Path) -> Result<ApiKeys, KeysError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| KeysError {
            file: file.clone(),
            line: None,
            message: format!("cannot read the API keys file: {e}"),
        })?;
        ApiKeys::parse(&text, &file)
    }

    /// Parses the text of a keys file; `file` names it in errors. The first fault found is the
    /// error: a malformed line, a second entry with a name or hash already seen, or a file
    /// with no key at all (which would shut every caller out without saying so).
    pub fn parse(text: &str, file: &str) -> Result<ApiKeys, KeysError> {
        let fault = |line: usize, message: String| KeysError {
            file: file.to_string(),
            line: Some(line),
            message,
        };
        let mut entries: Vec<Entry> = Vec::new();
        for (i, raw) in text.lines().enumerate() {
            let line = i + 1;
            let trimmed = raw.trim();
            if trimmed.is_empty() || trimmed.starts_with('#') {
                continue;
            }
            let (name, hex_hash) = trimmed.split_once(':').ok_or_else(|| {
                fault(
                    line,
                    "expected name:sha256-hex-of-key (no ':' on the line)".into(),
                )
            })?;
            let name = name.trim();
            valid_name(name).map_err(|m| fault(line, m))?;
            let mut hash = [0u8; 32];
            hex::decode_to_slice(hex_hash.trim(), &mut hash).map_err(|_| {
                fault(
                    line,
                    format!("the hash of key {name:?} is not 64 hexadecimal digits"),
                )
            })?;
            if let Some(first) = entries.iter().find(|e| e.owner.as_str() == name) {
                return Err(fault(
                    line,
                    format!("duplicate key name {name:?} (first on line {})", first.line),
                ));
            }
            if let Some(first) = entries.iter().find(|e| e.hash == hash) {
                return Err(fault(
                    line,
                    format!(
                        "the hash of {name:?} is already that of {:?} (line {}): one key \
                         would be two owners",
                        first.owner.as_str(),
                        first.line
                    ),
                ));
            }
            entries.push(Entry {
                owner: Owner::named(name),
                hash,
                line,
            });
        }
        if entries.is_empty() {
            return Err(KeysError {
                file: file.to_string(),
                line: None,
                message: "the API keys file holds no key".into(),
            });
        }
        Ok(ApiKeys {
            entries: entries.into(),
        })
    }

    /// The owner whose key `presented` is, if any. Every stored hash is compared, each in
    /// constant time, and the match is selected without a branch, so the time taken does not
    /// depend on which entry (if any) matched.
    pub fn verify(&self, presented: &str) -> Option<Owner> {
        let digest: [u8; 32] = Sha256::digest(presented.as_bytes()).into();
        let mut found = subtle::Choice::from(0);
        let mut index = 0u64;
        for (i, entry) in self.entries.iter().enumerate() {
            let equal = entry.hash.ct_eq(&digest);
            index = u64::conditional_select(&index, &(i as u64), equal);
            found |= equal;
        }
        bool::from(found).then(|| self.entries[index as usize].owner.clone())
    }

    /// How many keys the file holds.
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// Always false: a file without keys is refused. (Clippy asks for it beside `len`.)
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }
}

/// A key made by `mtsp keys new`: the key, shown once, and the keys-file line that admits it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct NewKey {
    pub key: String,
    pub line: String,
}

/// A fresh key for `name`: `mtsp_` and 32 bytes from the operating system's random source in
/// hexadecimal (256 bits: no guessing, and hashing without a salt is enough), with its line.
pub fn new_key(name: &str) -> Result<NewKey, String> {
    valid_name(name)?;
    let mut bytes = [0u8; 32];
    getrandom::fill(&mut bytes)
        .map_err(|e| format!("the operating system's random source failed: {e}"))?;
    let key = format!("{KEY_PREFIX}{}", hex::encode(bytes));
    let line = format!("{name}:{}", hex::encode(Sha256::digest(key.as_bytes())));
    Ok(NewKey { key, line })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sha256_hex(s: &str) -> String {
        hex::encode(Sha256::digest(s.as_bytes()))
    }

    fn file(lines: &[String]) -> String {
        lines.join("\n")
    }

    #[test]
    fn comments_and_blank_lines_are_skipped_and_each_key_verifies_as_its_owner() {
        let text = file(&[
            "# who may call".into(),
            String::new(),
            format!("ci:{}", sha256_hex("key-of-ci")),
            "   # indented comment".into(),
            format!(
                "  dispatch-2.eu : {}  \r",
                sha256_hex("key-of-dispatch").to_uppercase()
            ),
            "".into(),
        ]);
        let keys = ApiKeys::parse(&text, "keys.txt").unwrap();
        assert_eq!(keys.len(), 2);
        assert_eq!(keys.verify("key-of-ci"), Some(Owner::named("ci")));
        assert_eq!(
            keys.verify("key-of-dispatch"),
            Some(Owner::named("dispatch-2.eu"))
        );
        assert_eq!(format!("{keys:?}"), r#"{"ci", "dispatch-2.eu"}"#);
    }

    #[test]
    fn a_wrong_empty_or_near_key_verifies_as_nobody() {
        let keys = ApiKeys::parse(&format!("ci:{}", sha256_hex("secret")), "k").unwrap();
        for wrong in ["", "secre", "secret ", "Secret", "secretsecret"] {
            assert_eq!(keys.verify(wrong), None, "{wrong:?}");
        }
        // The stored hash itself is not a key.
        assert_eq!(keys.verify(&sha256_hex("secret")), None);
    }

    #[test]
    fn a_malformed_line_is_refused_naming_the_file_and_line() {
        let good = format!("ci:{}", sha256_hex("a"));
        let cases: &[(&str, &str)] = &[
            ("no-colon-here", "no ':'"),
            (":abcd", "1 to 64 characters"),
            ("bad name:00", "not ' '"),
            ("ci2:xyz", "not 64 hexadecimal digits"),
            ("ci2:abcd", "not 64 hexadecimal digits"),
            ("ci2:abcd # a comment", "not 64 hexadecimal digits"),
        ];
        for (bad, says) in cases {
            let text = file(&["# header".into(), good.clone(), bad.to_string()]);
            let e = ApiKeys::parse(&text, "/etc/mtsp/keys").unwrap_err();
            assert_eq!(e.file, "/etc/mtsp/keys");
            assert_eq!(e.line, Some(3), "{bad}");
            let shown = e.to_string();
            assert!(shown.starts_with("/etc/mtsp/keys line 3: "), "{shown}");
            assert!(shown.contains(says), "{bad}: {shown}");
        }
        let long = format!("{}:{}", "n".repeat(65), sha256_hex("b"));
        assert_eq!(ApiKeys::parse(&long, "k").unwrap_err().line, Some(1));
    }

    #[test]
    fn a_duplicate_name_or_hash_is_refused_naming_both_lines() {
        let e = ApiKeys::parse(
            &file(&[
                format!("ci:{}", sha256_hex("a")),
                format!("ops:{}", sha256_hex("b")),
                format!("ci:{}", sha256_hex("c")),
            ]),
            "k",
        )
        .unwrap_err();
        assert_eq!(e.line, Some(3));
        assert!(
            e.message
                .contains("duplicate key name \"ci\" (first on line 1)"),
            "{e}"
        );
        let e = ApiKeys::parse(
            &file(&[
                format!("ci:{}", sha256_hex("a")),
                format!("ops:{}", sha256_hex("a").to_uppercase()),
            ]),
            "k",
        )
        .unwrap_err();
        assert_eq!(e.line, Some(2));
        assert!(e.message.contains("\"ci\" (line 1)"), "{e}");
    }

    #[test]
    fn a_file_without_keys_or_that_cannot_be_read_is_refused() {
        let e = ApiKeys::parse("# nobody yet\n\n", "k").unwrap_err();
        assert_eq!(
            (e.line, e.to_string()),
            (None, "k: the API keys file holds no key".into())
        );
        let missing = std::env::temp_dir().join("mtsp-no-such-keys-file");
        let e = ApiKeys::load(&missing).unwrap_err();
        assert_eq!(e.file, missing.display().to_string());
        assert!(e.message.contains("cannot read"), "{e}");
    }

    #[test]
    fn a_new_key_is_fresh_prefixed_and_admitted_by_its_line() {
        let a = new_key("ci").unwrap();
        let b = new_key("ci").unwrap();
        assert_ne!(a.key, b.key, "two draws of 256 bits");
        let hex_part = a.key.strip_prefix(KEY_PREFIX).expect("the prefix");
        assert_eq!(hex_part.len(), 64);
        assert!(hex_part.chars().all(|c| c.is_ascii_hexdigit()));
        assert_eq!(a.line, format!("ci:{}", sha256_hex(&a.key)));
        let keys = ApiKeys::parse(
            &format!("{}\n{}", a.line, b.line.replace("ci:", "cd:")),
            "k",
        )
        .unwrap();
        assert_eq!(keys.verify(&a.key), Some(Owner::named("ci")));
        assert_eq!(keys.verify(&b.key), Some(Owner::named("cd")));
        assert!(new_key("no:colons").is_err());
        assert!(new_key("").is_err());
    }
}
