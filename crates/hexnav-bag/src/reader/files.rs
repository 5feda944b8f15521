//! Which files a bag is: a folder with `metadata.yaml` (or without, its
//! `.mcap` files in natural name order), its `metadata.yaml`, or one bare
//! file; and what each file's probe says.

use super::*;

/// Natural order for file names: digit runs compare as numbers, so
/// `bag_2.mcap` comes before `bag_10.mcap`.
pub(super) fn natural_cmp(a: &str, b: &str) -> Ordering {
    let (mut a, mut b) = (a.as_bytes(), b.as_bytes());
    loop {
        match (a.first(), b.first()) {
            (None, None) => return Ordering::Equal,
            (None, Some(_)) => return Ordering::Less,
            (Some(_), None) => return Ordering::Greater,
            (Some(x), Some(y)) if x.is_ascii_digit() && y.is_ascii_digit() => {
                let da = a.iter().take_while(|c| c.is_ascii_digit()).count();
                let db = b.iter().take_while(|c| c.is_ascii_digit()).count();
                let (na, nb) = (&a[..da], &b[..db]);
                let strip = |n: &[u8]| -> usize { n.iter().take_while(|&&c| c == b'0').count() };
                let (na, nb) = (&na[strip(na)..], &nb[strip(nb)..]);
                let order = na.len().cmp(&nb.len()).then_with(|| na.cmp(nb));
                if order != Ordering::Equal {
                    return order;
                }
                a = &a[da..];
                b = &b[db..];
            }
            (Some(x), Some(y)) => {
                if x != y {
                    return x.cmp(y);
                }
                a = &a[1..];
                b = &b[1..];
            }
        }
    }
}

/// The `.mcap` files of a bag path and its `metadata.yaml`, if any.
pub(super) fn resolve_files(path: &Path) -> Result<(Vec<PathBuf>, Option<BagMetadata>), BagError> {
    let kind = std::fs::metadata(path).map_err(|source| {
        if source.kind() == std::io::ErrorKind::NotFound {
            BagError::NotFound {
                path: path.to_path_buf(),
            }
        } else {
            BagError::Io {
                path: path.to_path_buf(),
                source,
            }
        }
    })?;
    if kind.is_file() {
        if path.file_name().is_some_and(|n| n == "metadata.yaml") {
            let folder = path.parent().unwrap_or(Path::new("."));
            return resolve_files(if folder.as_os_str().is_empty() {
                Path::new(".")
            } else {
                folder
            });
        }
        if path.extension().is_some_and(|e| e == "db3") {
            return Err(BagError::Sqlite3 {
                path: path.to_path_buf(),
            });
        }
        return Ok((vec![path.to_path_buf()], None));
    }
    let metadata_path = path.join("metadata.yaml");
    if metadata_path.is_file() {
        let (files, metadata) = listed_files(path, &metadata_path)?;
        return Ok((files, Some(metadata)));
    }
    Ok((folder_files(path)?, None))
}

/// The files the bag folder's `metadata.yaml` lists, and what it says.
fn listed_files(
    folder: &Path,
    metadata_path: &Path,
) -> Result<(Vec<PathBuf>, BagMetadata), BagError> {
    let text = std::fs::read_to_string(metadata_path).map_err(|source| BagError::Io {
        path: metadata_path.to_path_buf(),
        source,
    })?;
    let metadata = metadata_yaml::parse(&text, metadata_path)?;
    let files = metadata
        .relative_file_paths
        .iter()
        .map(|relative| {
            let listed = folder.join(relative);
            if listed.is_file() {
                return Ok(listed);
            }
            // Some writers list `folder/file`; rosbags reads the bare name.
            let bare = Path::new(relative)
                .file_name()
                .map(|name| folder.join(name));
            match bare {
                Some(bare) if bare.is_file() => Ok(bare),
                _ => Err(BagError::MissingFile { path: listed }),
            }
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok((files, metadata))
}

/// The `.mcap` files of a folder without `metadata.yaml`, in natural name
/// order.
fn folder_files(folder: &Path) -> Result<Vec<PathBuf>, BagError> {
    let io_error = |source| BagError::Io {
        path: folder.to_path_buf(),
        source,
    };
    let mut mcaps = Vec::new();
    let mut has_db3 = false;
    for entry in std::fs::read_dir(folder).map_err(io_error)? {
        let file = entry.map_err(io_error)?.path();
        match file.extension().and_then(|e| e.to_str()) {
            Some("mcap") if file.is_file() => mcaps.push(file),
            Some("db3") => has_db3 = true,
            _ => {}
        }
    }
    if mcaps.is_empty() {
        let path = folder.to_path_buf();
        return Err(if has_db3 {
            BagError::Sqlite3 { path }
        } else {
            BagError::NoMcapFiles { path }
        });
    }
    mcaps.sort_by(|a, b| natural_cmp(&a.to_string_lossy(), &b.to_string_lossy()));
    Ok(mcaps)
}

/// Channels, message counts and time range of one file.
pub(super) struct FileFacts {
    pub(super) channels: Vec<(Arc<Channel<'static>>, Option<u64>)>,
    pub(super) time_range_ns: Option<(u64, u64)>,
}

/// From the summary when it lists every channel with counts; otherwise from
/// one pass over the readable part of the file.
pub(super) fn file_facts(probe: &FileProbe) -> Result<FileFacts, BagError> {
    if let Some(summary) = &probe.summary {
        if let Some(stats) = &summary.stats {
            if summary.channels.len() == stats.channel_count as usize {
                let mut channels: Vec<_> = summary.channels.values().cloned().collect();
                channels.sort_by_key(|c| c.id);
                return Ok(FileFacts {
                    channels: channels
                        .into_iter()
                        .map(|c| {
                            let count = stats.channel_message_counts.get(&c.id).copied();
                            (c, Some(count.unwrap_or(0)))
                        })
                        .collect(),
                    time_range_ns: (stats.message_count > 0)
                        .then_some((stats.message_start_time, stats.message_end_time)),
                });
            }
        }
    }
    let mut pass = RecordPass::open(&probe.path, None)?;
    let mut counts: HashMap<u16, u64> = HashMap::new();
    let mut time_range: Option<(u64, u64)> = None;
    loop {
        match pass.next_step() {
            Step::Unit(messages) => {
                for message in messages {
                    *counts.entry(message.header.channel_id).or_default() += 1;
                    let t = message.header.log_time;
                    time_range = Some(time_range.map_or((t, t), |(s, e)| (s.min(t), e.max(t))));
                }
            }
            Step::Other => {}
            Step::End | Step::Damaged(_) => break,
        }
    }
    Ok(FileFacts {
        channels: pass
            .channels_in_order()
            .iter()
            .map(|c| (Arc::clone(c), Some(counts.get(&c.id).copied().unwrap_or(0))))
            .collect(),
        time_range_ns: time_range,
    })
}
