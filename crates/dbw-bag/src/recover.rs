//! Recovering a bag whose recorder was killed: the MCAP file then ends after its last
//! complete chunk, without summary or footer, and there is no `metadata.yaml`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::BagError;
use crate::metadata::QosProfile;
use crate::writer::{BagOptions, BagWriter, storage_file_name};

/// What `recover` did.
#[derive(Debug, Clone, PartialEq)]
pub enum Recovery {
    /// The bag was whole (its file ends with summary and footer, every message reads, and
    /// `metadata.yaml` is there): nothing was changed.
    Intact {
        /// Its MCAP file.
        file: PathBuf,
        /// Its messages.
        messages: u64,
    },
    /// The bag was rebuilt.
    Rebuilt(RecoverReport),
}

/// The bag's MCAP file: the one `metadata.yaml` names, or else the folder's only `.mcap`
/// file (never a name guessed from the folder's).
pub fn storage_file(dir: &Path) -> Result<PathBuf, BagError> {
    crate::check_bag_folder(dir)?;
    if let Ok(text) = std::fs::read_to_string(dir.join("metadata.yaml"))
        && let Ok(meta) = serde_norway::from_str::<crate::metadata::MetadataFile>(&text)
        && let Some(rel) = meta.rosbag2_bagfile_information.relative_file_paths.first()
    {
        return Ok(dir.join(rel));
    }
    let io = |source| BagError::Io {
        path: dir.to_path_buf(),
        source,
    };
    let mut mcaps = Vec::new();
    let mut others = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(io)? {
        let name = entry
            .map_err(io)?
            .file_name()
            .to_string_lossy()
            .into_owned();
        if name.ends_with(".mcap") {
            mcaps.push(name);
        } else {
            others.push(name);
        }
    }
    mcaps.sort();
    others.sort();
    match mcaps.as_slice() {
        [one] => Ok(dir.join(one)),
        [] => Err(BagError::NotABag {
            path: dir.to_path_buf(),
            why: format!(
                "no metadata.yaml and no .mcap file in it (found: {}): pass the folder the recorder wrote",
                if others.is_empty() {
                    "nothing".to_string()
                } else {
                    others.join(", ")
                }
            ),
        }),
        many => Err(BagError::NotABag {
            path: dir.to_path_buf(),
            why: format!(
                "no metadata.yaml and {} .mcap files ({}): recover each from a folder of its own",
                many.len(),
                many.join(", ")
            ),
        }),
    }
}

/// Whether `bytes` are a whole MCAP file: summary and footer present, every message read.
fn whole(bytes: &[u8]) -> Option<u64> {
    let summary = mcap::Summary::read(bytes).ok()??;
    let mut n = 0u64;
    for m in mcap::MessageStream::new(bytes).ok()? {
        m.ok()?;
        n += 1;
    }
    let counted: u64 = summary.stats.as_ref().map_or(n, |s| s.message_count);
    (counted == n).then_some(n)
}

/// What a recovery found.
#[derive(Debug, Clone, PartialEq)]
pub struct RecoverReport {
    /// The rebuilt bag.
    pub dir: PathBuf,
    /// Messages recovered per topic.
    pub counts: BTreeMap<String, u64>,
    /// Last log time recovered [ns].
    pub last_log_time_ns: Option<u64>,
    /// Why reading stopped (the damage), if it did before the end.
    pub stopped_at: Option<String>,
    /// Where the damaged file was kept.
    pub damaged_file: PathBuf,
}

/// Rebuilds bag `dir` in place from its MCAP file ([`storage_file`]): every message of
/// every complete chunk is kept, then the file gets its summary, indexes and footer back
/// and `metadata.yaml` is written. The damaged file is kept beside it as `*.mcap.damaged`
/// (or `.damaged.1`, ... when an earlier recovery left one). `custom_data` is carried over
/// from a `custom_data.yaml` the recorder left at start, if there is one. A whole bag is
/// left untouched ([`Recovery::Intact`]); a file with no complete message is an error.
pub fn recover(dir: &Path) -> Result<Recovery, BagError> {
    let io = |path: &Path, source| BagError::Io {
        path: path.to_path_buf(),
        source,
    };
    let file = storage_file(dir)?;
    let file_name = file
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| storage_file_name(dir));
    let bytes = std::fs::read(&file).map_err(|e| io(&file, e))?;
    if dir.join("metadata.yaml").is_file()
        && let Some(messages) = whole(&bytes)
    {
        return Ok(Recovery::Intact { file, messages });
    }
    // A second recovery must not overwrite the evidence of the first: the next free
    // `*.mcap.damaged`, `*.mcap.damaged.1`, ...
    let damaged = (0..)
        .map(|k| {
            if k == 0 {
                file.with_extension("mcap.damaged")
            } else {
                file.with_extension(format!("mcap.damaged.{k}"))
            }
        })
        .find(|p| !p.exists())
        .unwrap_or_else(|| file.with_extension("mcap.damaged"));
    let staging = dir.with_file_name(format!(
        "{}.recovering",
        dir.file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default()
    ));
    if staging.exists() {
        std::fs::remove_dir_all(&staging).map_err(|e| io(&staging, e))?;
    }
    let options = mcap::read::Options::IgnoreEndMagic;
    let stream = mcap::MessageStream::new_with_options(&bytes, options.into()).map_err(|e| {
        BagError::Mcap {
            path: file.clone(),
            message: e.to_string(),
        }
    })?;
    let mut writer = BagWriter::create_named(&staging, &file_name, &BagOptions::default())?;
    let mut ids: BTreeMap<u16, u16> = BTreeMap::new();
    let mut last = None;
    let mut stopped_at = None;
    for m in stream {
        let m = match m {
            Ok(m) => m,
            Err(e) => {
                stopped_at = Some(e.to_string());
                break;
            }
        };
        let id = match ids.get(&m.channel.id) {
            Some(id) => *id,
            None => {
                let (type_name, schema) = m
                    .channel
                    .schema
                    .as_ref()
                    .map(|s| {
                        (
                            s.name.clone(),
                            String::from_utf8_lossy(&s.data).into_owned(),
                        )
                    })
                    .unwrap_or_default();
                let qos = m
                    .channel
                    .metadata
                    .get("offered_qos_profiles")
                    .and_then(|t| serde_norway::from_str::<Vec<QosProfile>>(t).ok())
                    .unwrap_or_default();
                let id = writer.add_topic(&m.channel.topic, &type_name, &schema, &qos)?;
                ids.insert(m.channel.id, id);
                id
            }
        };
        writer.write(id, m.log_time, m.publish_time, &m.data)?;
        last = Some(m.log_time);
    }
    if last.is_none() {
        drop(writer);
        let _ = std::fs::remove_dir_all(&staging);
        return Err(BagError::NothingToRecover {
            path: file,
            bytes: bytes.len(),
            why: stopped_at.unwrap_or_else(|| "the file ends before its first message".into()),
        });
    }
    let custom_path = dir.join("custom_data.yaml");
    let mut custom: BTreeMap<String, String> = std::fs::read_to_string(&custom_path)
        .ok()
        .and_then(|t| serde_norway::from_str(&t).ok())
        .unwrap_or_default();
    custom.insert("recovered".into(), "true".into());
    let summary = writer.finish(custom)?;
    // Swap: keep the damaged file, move the rebuilt one and its metadata in.
    std::fs::rename(&file, &damaged).map_err(|e| io(&file, e))?;
    let rebuilt = staging.join(&file_name);
    std::fs::rename(&rebuilt, &file).map_err(|e| io(&rebuilt, e))?;
    let meta =
        std::fs::read_to_string(staging.join("metadata.yaml")).map_err(|e| io(&staging, e))?;
    crate::writer::write_metadata_file(dir, &meta)?;
    std::fs::remove_dir_all(&staging).map_err(|e| io(&staging, e))?;
    Ok(Recovery::Rebuilt(RecoverReport {
        dir: dir.to_path_buf(),
        counts: summary.counts,
        last_log_time_ns: last,
        stopped_at,
        damaged_file: damaged,
    }))
}
