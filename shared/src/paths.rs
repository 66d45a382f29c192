//! Where Glint finds its files (models, experiment files, the real frames): never the
//! folder the binary was built in, so an installed `glint`, or one copied to another
//! machine of a cell, finds what it needs from its configuration alone.
//!
//! A relative path in `cell.toml` (a model's weights) is looked up, first found wins:
//! 1. beside the config file in use (its folder: a *cell folder* holds `cell.toml`,
//!    `models/` and the experiment files);
//! 2. in the working directory;
//! 3. in the data directory: `$GLINT_DATA_DIR`, else `$XDG_DATA_HOME/glint`, else
//!    `~/.local/share/glint`.
//!
//! The config loader anchors the paths it finds beside the file
//! ([`crate::config::CellConfig::anchor`]); the rest are resolved by [`resolve`], and a
//! path found nowhere names every place tried ([`searched`]).

use std::path::{Path, PathBuf};

/// The data directory (see the module's list); None without any of its variables.
pub fn data_dir() -> Option<PathBuf> {
    data_dir_from(|k| std::env::var_os(k).filter(|v| !v.is_empty()).map(PathBuf::from))
}

/// [`data_dir`] from the environment `var` gives.
fn data_dir_from(var: impl Fn(&str) -> Option<PathBuf>) -> Option<PathBuf> {
    var("GLINT_DATA_DIR")
        .or_else(|| var("XDG_DATA_HOME").map(|d| d.join("glint")))
        .or_else(|| var("HOME").map(|h| h.join(".local/share/glint")))
}

/// The places a relative path is looked for after the config's folder: the working
/// directory, then the data directory `data`.
fn places(p: &Path, data: Option<PathBuf>) -> Vec<PathBuf> {
    let mut v = vec![p.to_path_buf()];
    v.extend(data.map(|d| d.join(p)));
    v
}

/// `p` as given when absolute, else the first of the working directory and the data
/// directory that holds it, else `p` unchanged (its reader's error then names it; add
/// [`searched`] to say where it was looked for).
pub fn resolve(p: impl AsRef<Path>) -> PathBuf {
    resolve_in(p.as_ref(), data_dir())
}

fn resolve_in(p: &Path, data: Option<PathBuf>) -> PathBuf {
    if p.is_absolute() {
        return p.to_path_buf();
    }
    places(p, data).into_iter().find(|c| c.exists()).unwrap_or_else(|| p.to_path_buf())
}

/// Where [`resolve`] looked for `p`, for an error message.
pub fn searched(p: impl AsRef<Path>) -> String {
    let p = p.as_ref();
    if p.is_absolute() {
        return p.display().to_string();
    }
    let list: Vec<String> = places(p, data_dir()).iter().map(|c| c.display().to_string()).collect();
    format!(
        "looked for {} (beside the config file, then in the working directory and the data directory)",
        list.join(", ")
    )
}

/// A relative `p` beside the config file in folder `dir`, when it is there.
pub fn beside(dir: &Path, p: &str) -> Option<String> {
    let path = Path::new(p);
    if p.is_empty() || path.is_absolute() {
        return None;
    }
    let c = dir.join(path);
    c.exists().then(|| c.display().to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The order of the search: the config's folder (through `beside`), the working
    /// directory, then the data directory; absolute paths as given.
    #[test]
    fn relative_paths_are_found_beside_the_config_then_in_the_data_directory() {
        let root = std::env::temp_dir().join(format!("glint-paths-{}", std::process::id()));
        let (cell, data) = (root.join("cell"), root.join("data"));
        std::fs::create_dir_all(cell.join("models")).expect("dir");
        std::fs::create_dir_all(data.join("models")).expect("dir");
        std::fs::write(cell.join("models/a.cbor"), b"a").expect("write");
        std::fs::write(data.join("models/b.cbor"), b"b").expect("write");
        assert_eq!(
            beside(&cell, "models/a.cbor").as_deref(),
            Some(cell.join("models/a.cbor").to_str().expect("utf-8"))
        );
        assert_eq!(beside(&cell, "models/b.cbor"), None);
        assert_eq!(beside(&cell, "/abs/x"), None);
        assert_eq!(beside(&cell, ""), None, "an empty path (a default) stays empty");
        let env = |vars: &'static [(&'static str, &'static str)]| {
            move |k: &str| vars.iter().find(|(n, _)| *n == k).map(|(_, v)| PathBuf::from(v))
        };
        assert_eq!(data_dir_from(env(&[("GLINT_DATA_DIR", "/d"), ("HOME", "/h")])), Some(PathBuf::from("/d")));
        assert_eq!(data_dir_from(env(&[("XDG_DATA_HOME", "/x"), ("HOME", "/h")])), Some(PathBuf::from("/x/glint")));
        assert_eq!(data_dir_from(env(&[("HOME", "/h")])), Some(PathBuf::from("/h/.local/share/glint")));
        assert_eq!(data_dir_from(env(&[])), None);
        assert_eq!(resolve_in(Path::new("models/b.cbor"), Some(data.clone())), data.join("models/b.cbor"));
        assert_eq!(resolve_in(Path::new("models/none.cbor"), Some(data.clone())), PathBuf::from("models/none.cbor"));
        assert_eq!(resolve_in(Path::new("/abs/x"), Some(data.clone())), PathBuf::from("/abs/x"));
        assert!(places(Path::new("m"), Some(data.clone())) == vec![PathBuf::from("m"), data.join("m")]);
        let _ = std::fs::remove_dir_all(&root);
    }
}
