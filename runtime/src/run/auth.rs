//! The authenticated link of protocol v2 (`docs/udp-protocol.md`): the
//! pre-shared key, its file, the session key and the frame tag.
//!
//! - **Key file**: the key as hexadecimal text (16 … 64 bytes, i.e. 32 … 128
//!   hex digits; surrounding white space ignored), in a regular file that
//!   only its owner can read or write (mode 0600 or 0400: any group or other
//!   permission is refused). The key is never printed: [`Key`]'s `Debug`
//!   says `Key(<redacted>)`, errors name only the file.
//! - **Session key**: K_s = HMAC-SHA256(K, "testlung-v2-session" ‖ N_host ‖
//!   N_bridge), with the 16-byte nonces of the HELLO exchange (each side
//!   draws its own from the operating system's random source), so frames
//!   of an old session do not verify in a new one.
//! - **Frame tag**: the first 16 bytes of HMAC-SHA256(key, frame bytes
//!   before the tag) (HMAC-SHA-256-128, as in RFC 4868), with K for the
//!   HELLO and its answer and K_s for every other frame, compared in
//!   constant time.
//!
//! HMAC: Krawczyk, Bellare, Canetti (1997), RFC 2104; SHA-256: FIPS 180-4.
//! Implementation: the RustCrypto crates `hmac` and `sha2`.

use std::path::Path;

use hmac::{KeyInit, Mac};

/// HMAC-SHA256 with a fixed key (its inner and outer pads precomputed;
/// cloned per frame, so tagging never re-keys or allocates).
pub type HmacSha256 = hmac::Hmac<sha2::Sha256>;

/// Length of a frame tag, bytes (HMAC-SHA256 truncated to 128 bits).
pub const TAG_LEN: usize = 16;
/// Length of a session nonce, bytes.
pub const NONCE_LEN: usize = 16;
/// Shortest and longest key, bytes.
pub const KEY_MIN: usize = 16;
pub const KEY_MAX: usize = 64;
/// Label of the session-key derivation.
pub const SESSION_LABEL: &[u8] = b"testlung-v2-session";

/// Error reading a key file; messages name the file, never the key.
#[derive(Debug, thiserror::Error)]
pub enum KeyError {
    #[error("key file {path}: {source}")]
    Io { path: String, source: std::io::Error },
    #[error("key file {path} has mode {mode:04o}: group or others may access it; allowed only the owner (chmod 600 {path})")]
    Permissions { path: String, mode: u32 },
    #[error("key file {path} is not a regular file")]
    NotAFile { path: String },
    #[error("key file {path}: expected {}…{} bytes as hexadecimal text ({}…{} hex digits), found {found}", KEY_MIN, KEY_MAX, 2 * KEY_MIN, 2 * KEY_MAX)]
    Format { path: String, found: String },
}

/// A pre-shared key (never printed).
#[derive(Clone)]
pub struct Key(Vec<u8>);

impl std::fmt::Debug for Key {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Key(<redacted>)")
    }
}

impl Key {
    /// A key from raw bytes (16 … 64).
    pub fn from_bytes(b: &[u8]) -> Option<Key> {
        (KEY_MIN..=KEY_MAX).contains(&b.len()).then(|| Key(b.to_vec()))
    }
    /// Parse the hexadecimal text of a key file.
    pub fn from_hex(text: &str) -> Option<Key> {
        let t = text.trim();
        if !t.len().is_multiple_of(2) || !t.bytes().all(|c| c.is_ascii_hexdigit()) {
            return None;
        }
        let bytes: Option<Vec<u8>> = (0..t.len() / 2).map(|i| u8::from_str_radix(&t[2 * i..2 * i + 2], 16).ok()).collect();
        Key::from_bytes(&bytes?)
    }
    /// Read a key file, checking its permissions first (owner only).
    pub fn load(path: &Path) -> Result<Key, KeyError> {
        use std::os::unix::fs::PermissionsExt;
        let name = path.display().to_string();
        let io = |source| KeyError::Io { path: name.clone(), source };
        let meta = std::fs::metadata(path).map_err(io)?;
        if !meta.is_file() {
            return Err(KeyError::NotAFile { path: name });
        }
        let mode = meta.permissions().mode() & 0o7777;
        if mode & 0o077 != 0 {
            return Err(KeyError::Permissions { path: name, mode });
        }
        let text = std::fs::read_to_string(path).map_err(io)?;
        let t = text.trim();
        Key::from_hex(t).ok_or_else(|| KeyError::Format {
            path: name.clone(),
            found: if t.bytes().all(|c| c.is_ascii_hexdigit()) { format!("{} hex digits", t.len()) } else { "other characters".into() },
        })
    }
    /// The keyed MAC.
    pub fn mac(&self) -> HmacSha256 {
        keyed(&self.0)
    }
}

fn keyed(k: &[u8]) -> HmacSha256 {
    // HMAC takes keys of any length; `new_from_slice` cannot fail for it.
    match <HmacSha256 as KeyInit>::new_from_slice(k) {
        Ok(m) => m,
        Err(_) => unreachable!("HMAC accepts every key length"),
    }
}

/// The session MAC from the long-term MAC and both nonces.
pub fn session_mac(long: &HmacSha256, host: &[u8; NONCE_LEN], bridge: &[u8; NONCE_LEN]) -> HmacSha256 {
    let mut m = long.clone();
    m.update(SESSION_LABEL);
    m.update(host);
    m.update(bridge);
    keyed(&m.finalize().into_bytes())
}

/// The 16-byte tag of `data` under `mac`.
#[inline]
pub fn tag(mac: &HmacSha256, data: &[u8]) -> [u8; TAG_LEN] {
    let mut m = mac.clone();
    m.update(data);
    let full = m.finalize().into_bytes();
    let mut t = [0u8; TAG_LEN];
    t.copy_from_slice(&full[..TAG_LEN]);
    t
}

/// Whether `t` is the tag of `data` under `mac` (constant-time compare).
#[inline]
pub fn verify(mac: &HmacSha256, data: &[u8], t: &[u8]) -> bool {
    let mut m = mac.clone();
    m.update(data);
    m.verify_truncated_left(t).is_ok()
}

/// A fresh nonce from the operating system's random source.
pub fn nonce() -> std::io::Result<[u8; NONCE_LEN]> {
    use std::io::Read;
    let mut n = [0u8; NONCE_LEN];
    std::fs::File::open("/dev/urandom")?.read_exact(&mut n)?;
    Ok(n)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// RFC 4231 test case 2 ("Jefe"), so the crate is HMAC-SHA256 as specified.
    #[test]
    fn rfc_4231_case_2() {
        let mut m = keyed(b"Jefe");
        m.update(b"what do ya want for nothing?");
        let out = m.finalize().into_bytes();
        let hex: String = out.iter().map(|b| format!("{b:02x}")).collect();
        assert_eq!(hex, "5bdcc146bf60754e6a042426089575c75a003f089d2739839dec58b964ec3843");
    }

    #[test]
    fn key_file_permissions_format_and_redaction() {
        use std::os::unix::fs::PermissionsExt;
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("k");
        std::fs::write(&p, "00112233445566778899aabbccddeeff\n").unwrap();
        std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o644)).unwrap();
        let e = Key::load(&p).unwrap_err().to_string();
        assert!(e.contains("mode 0644") && e.contains("chmod 600"), "{e}");
        std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o600)).unwrap();
        let k = Key::load(&p).unwrap();
        assert_eq!(format!("{k:?}"), "Key(<redacted>)");
        std::fs::write(&p, "0011").unwrap();
        let e = Key::load(&p).unwrap_err().to_string();
        assert!(e.contains("4 hex digits") && !e.contains("0011"), "{e}");
        std::fs::write(&p, "zz112233445566778899aabbccddeeff").unwrap();
        assert!(Key::load(&p).unwrap_err().to_string().contains("other characters"));
        assert!(Key::load(&dir.path().join("none")).is_err());
    }
}
