//! Where the front ends cache particle LUTs: `CUMULUS_CACHE_DIR`, else the user's cache folder
//! (`XDG_CACHE_HOME` or `~/.cache`; an empty one counts as unset), else the temporary folder.
//! `CUMULUS_CACHE_DIR` set but empty turns caching off.

use std::path::PathBuf;

/// The cache folder the environment names; `None`: caching off.
pub fn dir() -> Option<PathBuf> {
    let set = |name| std::env::var_os(name).filter(|v| !v.is_empty()).map(PathBuf::from);
    match std::env::var_os("CUMULUS_CACHE_DIR") {
        Some(dir) if dir.is_empty() => None,
        Some(dir) => Some(PathBuf::from(dir)),
        None => Some(
            set("XDG_CACHE_HOME")
                .map(|d| d.join("cumulus"))
                .or_else(|| set("HOME").map(|h| h.join(".cache").join("cumulus")))
                .unwrap_or_else(|| std::env::temp_dir().join("cumulus")),
        ),
    }
}

/// A LUT store caching in [`dir`].
pub fn store() -> cumulus::LutStore {
    cumulus::LutStore::new(dir())
}
