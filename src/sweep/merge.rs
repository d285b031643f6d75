//! `quadsim sweep merge DIR...`: the results folders of a sweep's shards (or of any slices of
//! it) joined into the results of the whole sweep, byte for byte what one unsharded run writes.

use std::path::{Path, PathBuf};

use crate::error::ScenarioError;

use super::results::{BASE_FILE, Results, SWEEP_FILE};

fn mismatch(part: &str, what: &str) -> ScenarioError {
    ScenarioError::Invalid {
        field: part.to_string(),
        value: what.to_string(),
        reason: "the folders are not results of one sweep".into(),
    }
}

/// Reads the results folders and joins their rows (each index once; a sample present in two
/// folders must have the same row in both).
pub fn merge(dirs: &[PathBuf]) -> Result<Results, ScenarioError> {
    let parts = dirs
        .iter()
        .map(|d| Ok((d.display().to_string(), Results::read_from(d)?)))
        .collect::<Result<Vec<_>, ScenarioError>>()?;
    merge_results(parts)
}

/// Joins results of one sweep held in memory, each named (by its folder, say) for the errors:
/// the rows of every part by index (each index once; a sample present in two parts must have the
/// same row in both), as [`merge`] joins folders.
pub fn merge_results(parts: Vec<(String, Results)>) -> Result<Results, ScenarioError> {
    let mut parts = parts.into_iter();
    let Some((_, mut merged)) = parts.next() else {
        return Err(ScenarioError::Invalid {
            field: "merge".into(),
            value: String::new(),
            reason: "give at least one results folder".into(),
        });
    };
    for (name, r) in parts {
        let (a, b) = (&merged.meta, &r.meta);
        if a.fingerprint != b.fingerprint {
            return Err(mismatch(
                &name,
                "a different sweep file or base scenario (fingerprint)",
            ));
        }
        if a.total != b.total || a.columns != b.columns || a.group_by != b.group_by {
            return Err(mismatch(&name, "different columns or sample counts"));
        }
        merged.rows.extend(r.rows);
    }
    merged.rows.sort_by_key(|r| r.index);
    let mut unique: Vec<super::results::SampleRow> = Vec::with_capacity(merged.rows.len());
    for row in std::mem::take(&mut merged.rows) {
        match unique.last() {
            Some(last) if last.index == row.index => {
                if *last != row {
                    return Err(ScenarioError::Invalid {
                        field: format!("sample {}", row.index),
                        value: String::new(),
                        reason: "two folders hold different rows for this sample".into(),
                    });
                }
            }
            _ => unique.push(row),
        }
    }
    merged.rows = unique;
    let m = &mut merged.meta;
    m.shard = None;
    m.done = merged.rows.len() as u64;
    m.failed = merged.rows.iter().filter(|r| r.failure.is_some()).count() as u64;
    m.complete = m.done == m.total;
    Ok(merged)
}

/// Merges `dirs` into `out`: the results files and the sweep file.
pub fn merge_into(dirs: &[PathBuf], out: &Path) -> Result<Results, ScenarioError> {
    let merged = merge(dirs)?;
    let mut kept = vec![SWEEP_FILE.to_string(), BASE_FILE.to_string()];
    // The base scenario's weights file, where the shards keep a copy (see `kept_weights_path`).
    if let Ok(text) = std::fs::read_to_string(dirs[0].join(BASE_FILE))
        && let Ok(base) = crate::scenario::Scenario::from_toml_str(&text, BASE_FILE)
    {
        kept.extend(super::runner::kept_weights_path(&base));
    }
    for name in &kept {
        if let Ok(bytes) = std::fs::read(dirs[0].join(name)) {
            super::runner::write_kept_file(&out.join(name), &bytes)?;
        }
    }
    merged.write_to(out)?;
    Ok(merged)
}
