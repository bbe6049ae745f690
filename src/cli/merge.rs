//! `ringsweep merge`: the folders of a sharded sweep (`sweep --shard K/N`, one per
//! cluster job) joined into exactly the folder one `sweep` would have written.

use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use clap::Args;

use ringsweep::output::{
    NPY_FILES, NPY_HEADER_BYTES, create_staging, csv_table, discard_staging, npy_header_bytes,
    npy_shape, publish,
};

use super::sweep::sweep_identity;

/// Arguments of `ringsweep merge`.
#[derive(Debug, Args)]
pub struct MergeArgs {
    /// The shards' output folders, in any order.
    #[arg(required = true)]
    shards: Vec<PathBuf>,
    /// Folder for the merged sweep.
    #[arg(long)]
    out: PathBuf,
}

/// One shard folder and its manifest.
struct ShardFolder {
    dir: PathBuf,
    manifest: serde_json::Value,
    index: u64,
    count: u64,
}

fn read_shard(dir: &Path) -> anyhow::Result<ShardFolder> {
    let path = dir.join("manifest.json");
    let text = std::fs::read_to_string(&path).with_context(|| {
        format!(
            "{}: no manifest.json, so no complete shard (an unfinished or failed shard leaves none)",
            dir.display()
        )
    })?;
    let manifest: serde_json::Value =
        serde_json::from_str(&text).with_context(|| format!("{}: not JSON", path.display()))?;
    let (Some(index), Some(count)) = (
        manifest["shard"]["index"].as_u64(),
        manifest["shard"]["count"].as_u64(),
    ) else {
        bail!(
            "{} is not a shard (its manifest has no \"shard\"; it was swept whole)",
            dir.display()
        );
    };
    Ok(ShardFolder {
        dir: dir.to_owned(),
        manifest,
        index,
        count,
    })
}

/// Checks that `shards` are all the shards of one sweep, each once; returns them in order.
fn complete_set(mut shards: Vec<ShardFolder>) -> anyhow::Result<Vec<ShardFolder>> {
    let first = &shards[0];
    let identity = sweep_identity(&first.manifest);
    for shard in &shards[1..] {
        if sweep_identity(&shard.manifest) != identity || shard.count != first.count {
            bail!(
                "{} holds shard {}/{} of another sweep than {} (shard {}/{}): preset hash, version, model, seed and setup count must match; {} vs {}",
                shard.dir.display(),
                shard.index,
                shard.count,
                first.dir.display(),
                first.index,
                first.count,
                sweep_identity(&shard.manifest),
                identity
            );
        }
    }
    shards.sort_by_key(|s| s.index);
    for pair in shards.windows(2) {
        if pair[0].index == pair[1].index {
            bail!(
                "shard {}/{} is given twice: {} and {}",
                pair[0].index,
                pair[0].count,
                pair[0].dir.display(),
                pair[1].dir.display()
            );
        }
    }
    let count = shards[0].count;
    let missing: Vec<String> = (1..=count)
        .filter(|k| !shards.iter().any(|s| s.index == *k))
        .map(|k| format!("{k}/{count}"))
        .collect();
    if !missing.is_empty() {
        bail!(
            "the set of shards is incomplete: shard(s) {} missing",
            missing.join(", ")
        );
    }
    Ok(shards)
}

/// The rows of every shard's .npy file `name`, concatenated under one header; `None`
/// when the shards do not have it.
fn merged_npy(shards: &[ShardFolder], name: &str) -> anyhow::Result<Option<Vec<u8>>> {
    let mut rows = 0u64;
    let mut columns = None;
    let mut data = Vec::new();
    for shard in shards {
        let path = shard.dir.join(name);
        if !path.exists() {
            if columns.is_some() {
                bail!("{}: missing, while other shards have it", path.display());
            }
            continue;
        }
        let bytes =
            std::fs::read(&path).with_context(|| format!("cannot read {}", path.display()))?;
        let Some((r, c)) = npy_shape(&bytes) else {
            bail!("{}: not an .npy file of ringsweep's", path.display());
        };
        if columns.is_some_and(|columns| columns != c) {
            bail!(
                "{}: {c} columns, other shards have {columns:?}",
                path.display()
            );
        }
        let expected = NPY_HEADER_BYTES + r as usize * c * 4;
        if bytes.len() != expected {
            bail!(
                "{}: {} bytes, its header says {expected}",
                path.display(),
                bytes.len()
            );
        }
        columns = Some(c);
        rows += r;
        data.extend_from_slice(&bytes[NPY_HEADER_BYTES..]);
    }
    Ok(columns.map(|c| {
        let mut out = npy_header_bytes(rows, c);
        out.extend(data);
        out
    }))
}

/// summary.json of all shards: their rows in order, written as `sweep` writes them.
fn merged_summary_json(shards: &[ShardFolder]) -> anyhow::Result<Vec<u8>> {
    let mut rows = Vec::new();
    for shard in shards {
        let path = shard.dir.join("summary.json");
        let text = std::fs::read_to_string(&path)
            .with_context(|| format!("cannot read {}", path.display()))?;
        let value: serde_json::Value =
            serde_json::from_str(&text).with_context(|| format!("{}: not JSON", path.display()))?;
        let Some(setups) = value["setups"].as_array() else {
            bail!("{}: no \"setups\" list", path.display());
        };
        rows.extend(setups.iter().cloned());
    }
    let mut out = String::from("{\"setups\": [");
    for (k, row) in rows.iter().enumerate() {
        out.push_str(if k == 0 { "\n  " } else { ",\n  " });
        out.push_str(&row.to_string());
    }
    out.push_str("\n]}\n");
    Ok(out.into_bytes())
}

/// summary.csv of all shards: one header (the same in every shard), their rows in order.
fn merged_summary_csv(shards: &[ShardFolder]) -> anyhow::Result<Vec<u8>> {
    let mut table: Vec<Vec<String>> = Vec::new();
    for shard in shards {
        let path = shard.dir.join("summary.csv");
        let bytes =
            std::fs::read(&path).with_context(|| format!("cannot read {}", path.display()))?;
        let mut reader = csv::ReaderBuilder::new()
            .has_headers(false)
            .from_reader(bytes.as_slice());
        for (k, record) in reader.records().enumerate() {
            let record: Vec<String> = record
                .with_context(|| format!("{}: not CSV", path.display()))?
                .iter()
                .map(str::to_owned)
                .collect();
            if k == 0 {
                match table.first() {
                    None => table.push(record),
                    Some(header) if *header == record => {}
                    Some(_) => bail!(
                        "{}: its header differs from the first shard's",
                        path.display()
                    ),
                }
            } else {
                table.push(record);
            }
        }
    }
    Ok(csv_table(&table))
}

/// Runs `ringsweep merge`.
pub fn run(args: &MergeArgs) -> anyhow::Result<()> {
    let shards = args
        .shards
        .iter()
        .map(|dir| read_shard(dir))
        .collect::<anyhow::Result<Vec<_>>>()?;
    let shards = complete_set(shards)?;
    let staging = create_staging(&args.out)?;
    let written = (|| -> anyhow::Result<Vec<PathBuf>> {
        let write = |name: &str, bytes: &[u8]| {
            let path = staging.join(name);
            std::fs::write(&path, bytes).with_context(|| format!("cannot write {}", path.display()))
        };
        write("summary.json", &merged_summary_json(&shards)?)?;
        write("summary.csv", &merged_summary_csv(&shards)?)?;
        for name in NPY_FILES {
            if let Some(bytes) = merged_npy(&shards, name)? {
                write(name, &bytes)?;
            }
        }
        // The figures of the sweep's first setups, from whichever shard drew them.
        for shard in &shards {
            for entry in std::fs::read_dir(&shard.dir)
                .with_context(|| format!("cannot list {}", shard.dir.display()))?
            {
                let name = entry?.file_name().to_string_lossy().into_owned();
                if name.ends_with(".png") && ringsweep::output::is_sweep_output(&name) {
                    std::fs::copy(shard.dir.join(&name), staging.join(&name))
                        .with_context(|| format!("cannot copy {name}"))?;
                }
            }
        }
        let mut manifest = shards[0].manifest.clone();
        let setups = manifest["setups_total"].as_u64().unwrap_or(0);
        let samples = manifest["speed_samples_per_setup"].as_u64().unwrap_or(0);
        let wall: f64 = shards
            .iter()
            .filter_map(|s| s.manifest["wall_time_s"].as_f64())
            .sum();
        if let Some(object) = manifest.as_object_mut() {
            object.remove("shard");
            object.insert("setups".to_owned(), setups.into());
            object.insert("solves".to_owned(), (setups * samples).into());
            object.insert("wall_time_s".to_owned(), wall.into());
            object.insert(
                "solves_per_s".to_owned(),
                ((setups * samples) as f64 / wall.max(1e-9)).into(),
            );
            object.insert(
                "merged_from".to_owned(),
                shards
                    .iter()
                    .map(|s| format!("shard {}/{}: {}", s.index, s.count, s.dir.display()))
                    .collect::<Vec<_>>()
                    .into(),
            );
            for key in ["coverage_npy", "coverage_unambiguous_npy", "energy_npy"] {
                if let Some(shape) = object.get_mut(key).and_then(|v| v.get_mut("shape")) {
                    shape[0] = setups.into();
                }
            }
        }
        Ok(publish(&staging, &args.out, &manifest)?)
    })();
    let written = match written {
        Ok(written) => written,
        Err(error) => {
            discard_staging(&staging);
            return Err(error.context(format!(
                "merge failed; nothing was written to {}",
                args.out.display()
            )));
        }
    };
    note!(
        "merged {} shard(s) of {} setups",
        shards.len(),
        shards[0].manifest["setups_total"]
    );
    for file in written {
        outln!("wrote {}", file.display());
    }
    Ok(())
}
