//! Files that travel inside the binary, so that an installed `hexnav` runs
//! its defaults from any directory: the trained capability weights and the
//! bundled map, under the relative names the defaults use
//! (`params/capability-hexapod.safetensors`, ...). A file of that name in
//! the working directory wins; any other path is read as given.

use std::path::Path;

/// Each bundled file: its name under the repository, its bytes.
const FILES: [(&str, &[u8]); 5] = [
    (
        "params/capability-hexapod.safetensors",
        include_bytes!("../params/capability-hexapod.safetensors"),
    ),
    (
        "params/capability-maze-news.safetensors",
        include_bytes!("../params/capability-maze-news.safetensors"),
    ),
    (
        "params/capability-maze-moore.safetensors",
        include_bytes!("../params/capability-maze-moore.safetensors"),
    ),
    (
        "params/capability-terrain.safetensors",
        include_bytes!("../params/capability-terrain.safetensors"),
    ),
    (
        "params/maps/hdl_map2.npy",
        include_bytes!("../params/maps/hdl_map2.npy"),
    ),
];

/// The bundled bytes of `path`, if it names a bundled file (as
/// `params/...`, or `./params/...`).
pub fn file(path: &Path) -> Option<&'static [u8]> {
    let path = path.strip_prefix(".").unwrap_or(path);
    FILES
        .iter()
        .find(|(name, _)| Path::new(name) == path)
        .map(|(_, bytes)| *bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bundled_files_are_found_by_their_default_names_only() {
        for (name, _) in FILES {
            assert!(file(Path::new(name)).is_some_and(|b| !b.is_empty()));
            assert!(file(&Path::new(".").join(name)).is_some());
        }
        assert!(file(Path::new("capability-hexapod.safetensors")).is_none());
        assert!(file(Path::new("/params/capability-hexapod.safetensors")).is_none());
        assert!(file(Path::new("other/params/capability-hexapod.safetensors")).is_none());
    }
}
