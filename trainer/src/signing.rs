//! The host side of signed blobs ([`mdn_core::signed`]): key files, signing
//! and checking, for `mdn-train keygen | sign | verify`.
//!
//! Key files are one line of text: a label, a space and the 32 key bytes in
//! hex (`MDN-ED25519-SECRET-KEY 9d61…` or `MDN-ED25519-PUBLIC-KEY d75a…`),
//! so that one is never taken for the other. A secret key file is created
//! with mode 0600 and never overwritten, and on Unix one that group or
//! others may read is refused. No secret key byte is printed, logged or
//! written anywhere but its own file.

use mdn_core::signed::{self, PublicKey, SignedError, KEY_LEN};
use std::fmt;
use std::path::{Path, PathBuf};

/// The label of a secret key file.
pub const SECRET_LABEL: &str = "MDN-ED25519-SECRET-KEY";
/// The label of a public key file.
pub const PUBLIC_LABEL: &str = "MDN-ED25519-PUBLIC-KEY";

/// Why a key file or a signing step failed; each names its file.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SigningError {
    /// The file could not be read or written.
    #[error("{path}: {error}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What the system said.
        error: std::io::Error,
    },
    /// The secret key file may be read by group or others.
    #[error("{path}: a secret key readable by group or others (mode {mode:03o}) is refused; chmod 600 it")]
    LoosePermissions {
        /// The file.
        path: PathBuf,
        /// Its permission bits.
        mode: u32,
    },
    /// The file is not a key file of the expected kind.
    #[error("{path}: not a {expected} file ({found})")]
    NotAKey {
        /// The file.
        path: PathBuf,
        /// The label expected.
        expected: &'static str,
        /// What was found instead.
        found: String,
    },
    /// The key file exists already (keygen never overwrites one).
    #[error("{path}: exists already; keygen does not overwrite a key")]
    Exists {
        /// The file.
        path: PathBuf,
    },
    /// The file to sign is not a blob mdn-core reads.
    #[error("{path}: not a blob mdn-core reads ({reason})")]
    NotABlob {
        /// The file.
        path: PathBuf,
        /// The loader's refusal.
        reason: String,
    },
    /// The signed container was refused.
    #[error("{path}: {error}")]
    Signed {
        /// The file.
        path: PathBuf,
        /// mdn-core's refusal.
        error: SignedError,
    },
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> SigningError + '_ {
    move |error| SigningError::Io { path: path.to_path_buf(), error }
}

/// A secret key, in memory only; its `Debug` shows nothing of it.
pub struct SecretKey([u8; KEY_LEN]);

impl fmt::Debug for SecretKey {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "SecretKey(public {})", hex(&self.public()))
    }
}

impl SecretKey {
    /// A fresh key from the operating system's random source.
    ///
    /// # Errors
    /// The random source's failure, as [`SigningError::Io`].
    pub fn generate() -> Result<SecretKey, SigningError> {
        let mut seed = [0u8; KEY_LEN];
        getrandom::fill(&mut seed).map_err(|e| SigningError::Io {
            path: PathBuf::from("(the system's random source)"),
            error: std::io::Error::other(e.to_string()),
        })?;
        Ok(SecretKey(seed))
    }

    /// Its public key's bytes.
    pub fn public(&self) -> [u8; KEY_LEN] {
        signed::public_key(&self.0)
    }

    /// The signed container of `blob` with `model_version`.
    ///
    /// # Errors
    /// A blob too long for the container.
    pub fn sign(&self, blob: &[u8], model_version: u32) -> Result<Vec<u8>, SignedError> {
        let len = signed::signed_len(blob.len()).ok_or(SignedError::PayloadTooLong { len: blob.len() })?;
        let mut out = vec![0u8; len];
        let n = signed::sign_into(&self.0, model_version, blob, &mut out)?;
        out.truncate(n);
        Ok(out)
    }

    /// Writes the key to a new file `path` (mode 0600; refused if it exists).
    ///
    /// # Errors
    /// [`SigningError::Exists`] or the system's error.
    pub fn write_new(&self, path: &Path) -> Result<(), SigningError> {
        use std::io::Write;
        let mut options = std::fs::OpenOptions::new();
        options.write(true).create_new(true);
        #[cfg(unix)]
        std::os::unix::fs::OpenOptionsExt::mode(&mut options, 0o600);
        let mut file = options.open(path).map_err(|e| match e.kind() {
            std::io::ErrorKind::AlreadyExists => SigningError::Exists { path: path.to_path_buf() },
            _ => SigningError::Io { path: path.to_path_buf(), error: e },
        })?;
        writeln!(file, "{SECRET_LABEL} {}", hex(&self.0)).map_err(io(path))
    }

    /// Reads a secret key file, refusing one that group or others may read
    /// (Unix).
    ///
    /// # Errors
    /// [`SigningError::LoosePermissions`], [`SigningError::NotAKey`] or the
    /// system's error.
    pub fn read(path: &Path) -> Result<SecretKey, SigningError> {
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let mode = std::fs::metadata(path).map_err(io(path))?.permissions().mode() & 0o777;
            if mode & 0o077 != 0 {
                return Err(SigningError::LoosePermissions { path: path.to_path_buf(), mode });
            }
        }
        read_key(path, SECRET_LABEL).map(SecretKey)
    }
}

/// Writes the public key `key` to `path` (a key file; replaces one).
///
/// # Errors
/// The system's error.
pub fn write_public(path: &Path, key: &[u8; KEY_LEN]) -> Result<(), SigningError> {
    std::fs::write(path, format!("{PUBLIC_LABEL} {}\n", hex(key))).map_err(io(path))
}

/// Reads a public key file.
///
/// # Errors
/// [`SigningError::NotAKey`] (also for bytes that are no curve point) or
/// the system's error.
pub fn read_public(path: &Path) -> Result<PublicKey, SigningError> {
    let bytes = read_key(path, PUBLIC_LABEL)?;
    PublicKey::from_bytes(&bytes).map_err(|e| SigningError::NotAKey {
        path: path.to_path_buf(),
        expected: PUBLIC_LABEL,
        found: e.to_string(),
    })
}

fn read_key(path: &Path, label: &'static str) -> Result<[u8; KEY_LEN], SigningError> {
    let text = std::fs::read_to_string(path).map_err(io(path))?;
    let not_a_key = |found: String| SigningError::NotAKey { path: path.to_path_buf(), expected: label, found };
    let line = text.trim_end_matches(['\n', '\r']);
    let Some((found_label, value)) = line.split_once(' ') else {
        return Err(not_a_key("no label".into()));
    };
    if found_label != label {
        return Err(not_a_key(format!("its label is {found_label:?}")));
    }
    // The value is not echoed: in a secret key file it is the secret.
    if value.len() != 2 * KEY_LEN || line.contains('\n') {
        return Err(not_a_key(format!("{} characters after the label, not {}", value.len(), 2 * KEY_LEN)));
    }
    let mut key = [0u8; KEY_LEN];
    for (i, k) in key.iter_mut().enumerate() {
        *k = value
            .get(2 * i..2 * i + 2)
            .and_then(|h| u8::from_str_radix(h, 16).ok())
            .ok_or_else(|| not_a_key("a character that is not hex".into()))?;
    }
    Ok(key)
}

/// The bytes in lowercase hex.
pub fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// What a blob to be signed is: its format's name, if mdn-core reads it
/// (a network blob, f32 or fixed point; an ensemble; novelty signals).
///
/// # Errors
/// [`SigningError::NotABlob`] naming the loader's refusal; a container that
/// is signed already is refused too.
pub fn blob_format(path: &Path, bytes: &[u8]) -> Result<&'static str, SigningError> {
    let refuse = |reason: String| SigningError::NotABlob { path: path.to_path_buf(), reason };
    match bytes.get(..4) {
        Some(m) if m == signed::SIGNED_MAGIC => Err(refuse("it is signed already".into())),
        Some(m) if m == mdn_core::ensemble::ENSEMBLE_MAGIC => mdn_core::ensemble::EnsembleBlob::parse(bytes)
            .map(|_| "ensemble blob (MDNE)")
            .map_err(|e| refuse(e.to_string())),
        Some(m) if m == mdn_core::novelty::blob::NOVELTY_MAGIC => mdn_core::novelty::blob::NoveltyBlob::parse(bytes)
            .map(|_| "novelty blob (MDNV)")
            .map_err(|e| refuse(e.to_string())),
        _ => match mdn_core::fixed::QBlob::parse(bytes) {
            Ok(_) => Ok("fixed-point network blob (MDNB v2)"),
            Err(_) => {
                mdn_core::Blob::parse(bytes).map(|_| "f32 network blob (MDNB v1)").map_err(|e| refuse(e.to_string()))
            }
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn key_files_round_trip_and_refuse_each_other() {
        let dir = tempfile::tempdir().unwrap();
        let key = SecretKey::generate().unwrap();
        let (secret, public) = (dir.path().join("k"), dir.path().join("k.pub"));
        key.write_new(&secret).unwrap();
        write_public(&public, &key.public()).unwrap();
        assert_eq!(SecretKey::read(&secret).unwrap().public(), key.public());
        assert_eq!(read_public(&public).unwrap().to_bytes(), key.public());
        assert!(matches!(key.write_new(&secret), Err(SigningError::Exists { .. })), "never overwritten");
        assert!(matches!(read_public(&secret), Err(SigningError::NotAKey { .. })));
        assert!(matches!(
            SecretKey::read(&public),
            Err(SigningError::LoosePermissions { .. } | SigningError::NotAKey { .. })
        ));
        let text = std::fs::read_to_string(&secret).unwrap();
        let e = read_public(&secret).unwrap_err().to_string();
        assert!(!e.contains(&text[SECRET_LABEL.len() + 1..SECRET_LABEL.len() + 9]), "the secret is not echoed: {e}");
        assert!(!format!("{key:?}").contains(&text[SECRET_LABEL.len() + 1..SECRET_LABEL.len() + 9]));
    }

    #[cfg(unix)]
    #[test]
    fn a_secret_key_others_can_read_is_refused() {
        use std::os::unix::fs::PermissionsExt;
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("k");
        SecretKey::generate().unwrap().write_new(&path).unwrap();
        assert_eq!(std::fs::metadata(&path).unwrap().permissions().mode() & 0o777, 0o600);
        for mode in [0o640, 0o604, 0o644] {
            std::fs::set_permissions(&path, std::fs::Permissions::from_mode(mode)).unwrap();
            let e = SecretKey::read(&path).unwrap_err();
            assert!(matches!(e, SigningError::LoosePermissions { mode: m, .. } if m == mode), "{mode:o}: {e}");
        }
    }

    #[test]
    fn malformed_key_files_are_refused_by_name() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("p");
        for text in [
            "",
            "MDN-ED25519-PUBLIC-KEY",
            "MDN-ED25519-PUBLIC-KEY abcd",
            &format!("{PUBLIC_LABEL} {}", "zz".repeat(32)),
        ] {
            std::fs::write(&path, text).unwrap();
            let e = read_public(&path).unwrap_err();
            assert!(matches!(e, SigningError::NotAKey { .. }) && e.to_string().contains("p:"), "{text:?}: {e}");
        }
        // Valid hex that is no curve point (y = 2).
        std::fs::write(&path, format!("{PUBLIC_LABEL} 02{}", "00".repeat(31))).unwrap();
        assert!(read_public(&path).unwrap_err().to_string().contains("not a valid Ed25519 point"));
    }
}
