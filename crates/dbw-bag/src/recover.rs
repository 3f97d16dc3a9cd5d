//! Recovering a bag whose recorder was killed: the MCAP file then ends after its last
//! complete chunk, without summary or footer, and there is no `metadata.yaml`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::BagError;
use crate::metadata::QosProfile;
use crate::writer::{BagOptions, BagWriter, storage_file_name};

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

/// Rebuilds bag `dir` in place from its MCAP file: every message of every complete chunk
/// is kept, then the file gets its summary, indexes and footer back and `metadata.yaml` is
/// written. The damaged file is kept beside it as `*.mcap.damaged` (or `.damaged.1`, ...
/// when an earlier recovery left one). `custom_data` is
/// carried over from a `custom_data.yaml` the recorder left at start, if there is one.
pub fn recover(dir: &Path) -> Result<RecoverReport, BagError> {
    let io = |path: &Path, source| BagError::Io {
        path: path.to_path_buf(),
        source,
    };
    let file = dir.join(storage_file_name(dir));
    let bytes = std::fs::read(&file).map_err(|e| io(&file, e))?;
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
    let mut writer =
        BagWriter::create_named(&staging, &storage_file_name(dir), &BagOptions::default())?;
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
    let custom_path = dir.join("custom_data.yaml");
    let mut custom: BTreeMap<String, String> = std::fs::read_to_string(&custom_path)
        .ok()
        .and_then(|t| serde_norway::from_str(&t).ok())
        .unwrap_or_default();
    custom.insert("recovered".into(), "true".into());
    let summary = writer.finish(custom)?;
    // Swap: keep the damaged file, move the rebuilt one and its metadata in.
    std::fs::rename(&file, &damaged).map_err(|e| io(&file, e))?;
    let rebuilt = staging.join(storage_file_name(dir));
    std::fs::rename(&rebuilt, &file).map_err(|e| io(&rebuilt, e))?;
    let meta =
        std::fs::read_to_string(staging.join("metadata.yaml")).map_err(|e| io(&staging, e))?;
    crate::writer::write_metadata_file(dir, &meta)?;
    std::fs::remove_dir_all(&staging).map_err(|e| io(&staging, e))?;
    Ok(RecoverReport {
        dir: dir.to_path_buf(),
        counts: summary.counts,
        last_log_time_ns: last,
        stopped_at,
        damaged_file: damaged,
    })
}
