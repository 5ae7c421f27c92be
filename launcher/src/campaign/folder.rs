//! The campaign folder: `campaign.json` (what the campaign is, [`super::manifest`]), the
//! results CSV (appended as runs finish, so an interrupted campaign keeps them), and the final
//! JSON ([`super::results`]) and PNG.

use super::manifest::Manifest;
use super::plan::Plan;
use super::record::{from_line, header, is_legacy_header, to_line, RunRecord};
use super::shard::Shard;
use anyhow::{anyhow, bail, Context};
use hawk_output::atomic::write_atomic;
use hawk_output::json_file;
use std::fs::{self, File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};

/// File naming what the folder's campaign is; checked by `--resume`.
pub const MANIFEST: &str = "campaign.json";

/// The results CSV of `plan` in `dir`: `compare.csv` or `sweep.csv`.
pub fn csv_path(dir: &Path, plan: &Plan) -> PathBuf {
    dir.join(format!("{}.csv", plan.kind.stem()))
}

/// The results JSON of `plan` in `dir`: `compare.json` or `sweep.json`.
pub fn json_path(dir: &Path, plan: &Plan) -> PathBuf {
    dir.join(format!("{}.json", plan.kind.stem()))
}

/// The table CSV of `plan` in `dir`: `compare_table.csv` or `sweep_table.csv`.
pub fn table_csv_path(dir: &Path, plan: &Plan) -> PathBuf {
    dir.join(format!("{}_table.csv", plan.kind.stem()))
}

/// The plot of `plan` in `dir`: `compare.png` or `sweep.png`.
pub fn png_path(dir: &Path, plan: &Plan) -> PathBuf {
    dir.join(format!("{}.png", plan.kind.stem()))
}

/// The default folder: `runs/<scenario>-compare` or `runs/<scenario>-sweep-<key>`; a new
/// campaign takes the first unused numbered variant, a resumed one the base name.
pub fn default_dir(plan: &Plan, resume: bool) -> PathBuf {
    let name = plan
        .points
        .first()
        .map(|p| p.scenario.name.clone())
        .unwrap_or_default();
    let tail = match &plan.kind {
        super::plan::Kind::Compare => "compare".to_string(),
        super::plan::Kind::Sweep { key } => format!(
            "sweep-{}",
            key.chars()
                .map(|c| if c.is_ascii_alphanumeric() || "._-".contains(c) {
                    c
                } else {
                    '_'
                })
                .collect::<String>()
        ),
    };
    let base = PathBuf::from("runs").join(format!("{name}-{tail}"));
    if resume || !base.exists() {
        return base;
    }
    (2..)
        .map(|k| PathBuf::from(format!("{}-{k}", base.display())))
        .find(|p| !p.exists())
        .unwrap_or(base)
}

/// Reads the rows of an earlier (possibly interrupted) campaign. A last line cut short by
/// a kill (no newline, not parseable) is dropped; any other bad line is an error.
pub fn read_rows(path: &Path, sweep: bool) -> anyhow::Result<Vec<RunRecord>> {
    let text =
        fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let mut lines = text.split('\n').enumerate().peekable();
    match lines.next() {
        Some((_, h)) if h.trim_end_matches('\r') == header(sweep) => {}
        Some((_, h)) if is_legacy_header(h.trim_end_matches('\r'), sweep) => bail!(
            "{}: written by an earlier hawk, without the failure-cause and churn columns; its runs cannot be resumed exactly (start over with --force, or use another --out)",
            path.display()
        ),
        _ => bail!(
            "{}: not a {} results file (unexpected header)",
            path.display(),
            if sweep { "sweep" } else { "compare" }
        ),
    }
    let mut rows = Vec::new();
    while let Some((i, line)) = lines.next() {
        let line = line.trim_end_matches('\r');
        let last = lines.peek().is_none();
        if line.is_empty() {
            continue;
        }
        match from_line(line, sweep) {
            Ok(r) => rows.push(r),
            Err(_) if last => {}
            Err(e) => bail!("{}:{}: {e}", path.display(), i + 1),
        }
    }
    Ok(rows)
}

/// The CSV with `rows` in the given order.
pub fn csv_text(rows: &[RunRecord], sweep: bool) -> String {
    let mut s = header(sweep);
    s.push('\n');
    for r in rows {
        s.push_str(&to_line(r, sweep));
        s.push('\n');
    }
    s
}

/// Makes `dir` ready for `plan` (or its `shard`); returns the rows already finished there
/// (resume only). Input errors (wrong folder, other campaign, other shard) are `Err` with one
/// line naming the folder.
pub fn prepare(
    dir: &Path,
    plan: &Plan,
    resume: bool,
    force: bool,
    shard: Option<Shard>,
) -> anyhow::Result<Vec<RunRecord>> {
    let manifest_path = dir.join(MANIFEST);
    let sweep = plan.kind.is_sweep();
    let ours = Manifest::of(plan, shard);
    if resume {
        if !manifest_path.exists() {
            bail!(
                "--resume: {} holds no campaign ({} is missing)",
                dir.display(),
                MANIFEST
            );
        }
        let theirs: Manifest =
            json_file::read(&manifest_path).map_err(|e| anyhow!("--resume: unreadable: {e}"))?;
        if theirs.fingerprint != ours.fingerprint {
            let what = theirs.how_differs(&ours);
            bail!(
                "--resume: {} is a different campaign: {what} (start a new one with another --out, or --force to replace it)",
                dir.display()
            );
        }
        if theirs.shard != ours.shard {
            let what = |m: &Manifest| match m.shard {
                Some(s) => format!("shard {s} of the campaign"),
                None => "the whole campaign".to_string(),
            };
            bail!(
                "--resume: {} holds {}, not {} (resume it with the --shard it was started with)",
                dir.display(),
                what(&theirs),
                what(&ours)
            );
        }
        let csv = csv_path(dir, plan);
        let rows = if csv.exists() {
            read_rows(&csv, sweep)?
        } else {
            Vec::new()
        };
        // Rewrite without a cut-off last line, so appending starts on a fresh line.
        write_atomic(&csv, csv_text(&rows, sweep))?;
        return Ok(rows);
    }
    if manifest_path.exists() && !force {
        bail!(
            "--out {}: holds a campaign already (--resume continues it, --force starts over)",
            dir.display()
        );
    }
    if dir.exists()
        && !force
        && fs::read_dir(dir)
            .map(|mut d| d.next().is_some())
            .unwrap_or(false)
    {
        bail!(
            "--out {}: folder exists and is not empty (use --force to write into it)",
            dir.display()
        );
    }
    fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    for p in [
        csv_path(dir, plan),
        json_path(dir, plan),
        png_path(dir, plan),
    ] {
        if p.exists() {
            fs::remove_file(&p).with_context(|| format!("cannot replace {}", p.display()))?;
        }
    }
    write_atomic(&manifest_path, &json_file::to_sorted_text(&ours)?)?;
    write_atomic(&csv_path(dir, plan), csv_text(&[], sweep))?;
    Ok(Vec::new())
}

/// Appends rows to the results CSV as they finish, one write and flush per row.
pub struct Appender {
    file: File,
    sweep: bool,
}

impl Appender {
    /// Opens the folder's results CSV, already prepared with its header, for appending.
    pub fn open(dir: &Path, plan: &Plan) -> anyhow::Result<Appender> {
        let path = csv_path(dir, plan);
        let file = OpenOptions::new()
            .append(true)
            .open(&path)
            .with_context(|| format!("cannot open {}", path.display()))?;
        Ok(Appender {
            file,
            sweep: plan.kind.is_sweep(),
        })
    }

    /// Appends `r` as one line of the CSV and flushes it.
    pub fn push(&mut self, r: &RunRecord) -> anyhow::Result<()> {
        let line = to_line(r, self.sweep) + "\n";
        self.file
            .write_all(line.as_bytes())
            .and_then(|()| self.file.flush())
            .context("appending to the results CSV")
    }
}
