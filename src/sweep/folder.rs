//! A results folder opened to be looked at (the app's "Sweep results" window): its rows, their
//! per-group summary and the sweep that drew them, so that any sample's full scenario can be
//! regenerated and flown. From the folder on disk, or from the texts of its files (a browser
//! upload, which has no file system). No egui: the window is `app::sweep_view`.

use std::path::{Path, PathBuf};

use crate::input_file::{MAX_SCENARIO_FILE_BYTES, MAX_SWEEP_RESULTS_FILE_BYTES, read_text_limited};
use crate::scenario::{Scenario, ScenarioError};

use super::results::{BASE_FILE, CSV_FILE, META_FILE, Results, ResultsMeta, SWEEP_FILE, Summary};
use super::runner::fingerprint;
use super::sampler::Sampler;
use super::spec::SweepSpec;

/// A results folder read for viewing.
#[derive(Clone, Debug)]
pub struct OpenedSweep {
    /// Where it came from (the folder, or the uploaded files' names), for messages.
    pub origin: String,
    /// The rows.
    pub results: Results,
    /// Their summary per group ([`Results::summary`], as `summary.json` holds it).
    pub summary: Summary,
    /// The sweep that drew the samples, or why the folder cannot regenerate them (no
    /// `sweep.toml`, a base scenario that cannot be found).
    pub spec: Result<SweepSpec, String>,
    /// Set when the sweep file and base scenario found are not those that produced the rows
    /// (their fingerprint differs from `sweep.json`'s): a flown sample may differ from its row.
    pub warning: Option<String>,
    /// An upload's other files by name (the base scenario's own weights file, say): with no
    /// file system to find it in, [`Self::scenario_of`] takes the weights from here.
    pub attachments: Vec<(String, String)>,
    /// When the folder is a family of a benchmark (`quadsim benchmark`'s results folder holds
    /// one per family beside its report): the report and the other families.
    pub benchmark: Option<BenchmarkReport>,
}

/// A benchmark's report and its families' folders, beside which a family's folder lies.
#[derive(Clone, Debug, PartialEq)]
pub struct BenchmarkReport {
    /// The benchmark's results folder.
    pub dir: PathBuf,
    /// Its `report.md`.
    pub text: String,
    /// Its families, in the suite's order (each a results folder `dir/NAME`).
    pub families: Vec<String>,
}

impl BenchmarkReport {
    /// The report of the benchmark folder `dir`, if it is one (it holds `report.md` and
    /// `suite.toml`).
    pub fn of_dir(dir: &Path) -> Option<Self> {
        use super::benchmark::{REPORT_FILE, SUITE_FILE};
        let text = read_text_limited(
            &dir.join(REPORT_FILE),
            MAX_SCENARIO_FILE_BYTES,
            "benchmark report",
        )
        .ok()?;
        let suite_text =
            read_text_limited(&dir.join(SUITE_FILE), MAX_SCENARIO_FILE_BYTES, "suite").ok()?;
        let suite =
            super::benchmark::Suite::from_toml_str(&suite_text, SUITE_FILE, Some(dir)).ok()?;
        let families = suite
            .families
            .iter()
            .map(|f| f.name.clone())
            .filter(|n| dir.join(n).join(META_FILE).is_file())
            .collect();
        Some(Self {
            dir: dir.to_path_buf(),
            text,
            families,
        })
    }
}

fn missing(origin: &str, name: &str) -> ScenarioError {
    ScenarioError::Io {
        path: origin.to_string(),
        message: format!(
            "no {name}: a sweep's results folder holds {CSV_FILE}, {META_FILE}, {SWEEP_FILE} and \
             {BASE_FILE} (open the folder, or upload those files together)"
        ),
    }
}

impl OpenedSweep {
    /// Reads a results folder (or the folder of a file inside it, such as its `results.csv`),
    /// each file bounded in size ([`read_text_limited`]).
    pub fn open_dir(path: &Path) -> Result<Self, ScenarioError> {
        let dir: PathBuf = if path.is_file() {
            path.parent().map(Path::to_path_buf).unwrap_or_default()
        } else {
            path.to_path_buf()
        };
        // A benchmark's folder: its first family, with the report.
        if !dir.join(META_FILE).is_file()
            && let Some(report) = BenchmarkReport::of_dir(&dir)
            && let Some(first) = report.families.first()
        {
            return Self::open_dir(&dir.join(first));
        }
        let mut files = Vec::new();
        for (name, max, what) in [
            (META_FILE, MAX_SCENARIO_FILE_BYTES, "sweep metadata file"),
            (CSV_FILE, MAX_SWEEP_RESULTS_FILE_BYTES, "sweep results file"),
            (SWEEP_FILE, MAX_SCENARIO_FILE_BYTES, "sweep file"),
            (BASE_FILE, MAX_SCENARIO_FILE_BYTES, "scenario file"),
        ] {
            let p = dir.join(name);
            if !p.exists() && (name == SWEEP_FILE || name == BASE_FILE) {
                continue;
            }
            files.push((name.to_string(), read_text_limited(&p, max, what)?));
        }
        let mut opened = Self::from_files(&dir.display().to_string(), &files, Some(&dir))?;
        opened.benchmark = dir.parent().and_then(BenchmarkReport::of_dir);
        Ok(opened)
    }

    /// A results folder from its files' texts, by file name (`results.csv`, `sweep.json`, and
    /// for regenerating samples `sweep.toml` and `base.toml`; other names are ignored). `dir` is
    /// the folder on disk (a base scenario given as a path resolves against it); `None` for an
    /// upload: files the scenarios name resolve against the built-in assets.
    pub fn from_files(
        origin: &str,
        files: &[(String, String)],
        dir: Option<&Path>,
    ) -> Result<Self, ScenarioError> {
        let text = |name: &str| {
            files
                .iter()
                .find(|(n, _)| n == name)
                .map(|(_, t)| t.as_str())
        };
        let where_ = |name: &str| match dir {
            Some(d) => d.join(name),
            None => PathBuf::from(name),
        };
        let meta_text = text(META_FILE).ok_or_else(|| missing(origin, META_FILE))?;
        let meta: ResultsMeta = serde_json::from_str(meta_text).map_err(|e| ScenarioError::Io {
            path: where_(META_FILE).display().to_string(),
            message: e.to_string(),
        })?;
        let csv = text(CSV_FILE).ok_or_else(|| missing(origin, CSV_FILE))?;
        let results = Results::read_csv(meta, csv, &where_(CSV_FILE))?;
        let summary = results.summary();
        let (spec, warning) = match text(SWEEP_FILE) {
            None => (
                Err(format!(
                    "{origin} has no {SWEEP_FILE}: the samples' scenarios cannot be regenerated"
                )),
                None,
            ),
            Some(sweep) => Self::spec_of(
                sweep,
                text(BASE_FILE),
                &results.meta,
                &where_(SWEEP_FILE),
                dir,
            ),
        };
        let known = [META_FILE, CSV_FILE, SWEEP_FILE, BASE_FILE];
        let attachments = match dir {
            Some(_) => Vec::new(),
            None => files
                .iter()
                .filter(|(n, _)| !known.contains(&n.as_str()))
                .cloned()
                .collect(),
        };
        Ok(Self {
            origin: origin.to_string(),
            results,
            summary,
            spec,
            warning,
            attachments,
            benchmark: None,
        })
    }

    /// The sweep of the folder: the sweep file with its base resolved as when it ran (a built-in
    /// name, or a path against the folder), or else with the folder's `base.toml`; the first
    /// whose fingerprint is the rows' one.
    fn spec_of(
        sweep: &str,
        base: Option<&str>,
        meta: &ResultsMeta,
        sweep_path: &Path,
        dir: Option<&Path>,
    ) -> (Result<SweepSpec, String>, Option<String>) {
        let origin = sweep_path.display().to_string();
        let as_written = SweepSpec::from_toml_str(sweep, &origin, dir);
        if let Ok(s) = &as_written
            && fingerprint(s) == meta.fingerprint
        {
            return (as_written.map_err(|e| e.to_string()), None);
        }
        let with_base = base.map(|text| {
            let base_origin = sweep_path.with_file_name(BASE_FILE).display().to_string();
            let scenario = match dir {
                Some(d) => Scenario::from_toml_str(text, &base_origin).map(|mut s| {
                    s.base_dir = Some(d.to_path_buf());
                    s
                }),
                None => Scenario::from_shared_toml(text, &base_origin),
            };
            scenario.and_then(|b| SweepSpec::from_toml_str_with_base(sweep, &origin, b))
        });
        let differs = || {
            Some(format!(
                "{origin} and its base scenario are not those that produced these results (the \
                 fingerprint differs from {META_FILE}'s): a flown sample may differ from its row"
            ))
        };
        match (as_written, with_base) {
            (_, Some(Ok(s))) if fingerprint(&s) == meta.fingerprint => (Ok(s), None),
            (_, Some(Ok(s))) => (Ok(s), differs()),
            (Ok(s), _) => (Ok(s), differs()),
            (Err(e), Some(Err(b))) => (Err(format!("{e}; {BASE_FILE}: {b}")), None),
            (Err(e), None) => (Err(e.to_string()), None),
        }
    }

    /// The full scenario of sample `index`, as `quadsim sweep FILE --sample INDEX --print` gives it.
    /// Uploaded: a weights file the scenario names (not a built-in one) that came with the upload,
    /// matched by file name, is written into the scenario as both critics' explicit initial
    /// weights (what loading the file does), so that the sample flies, and any link to it too.
    pub fn scenario_of(&self, index: u64) -> Result<Scenario, String> {
        let spec = self.spec.as_ref().map_err(Clone::clone)?;
        if index >= spec.total() {
            return Err(format!(
                "sample {index}: the sweep has samples 0 to {}",
                spec.total().saturating_sub(1)
            ));
        }
        let sampler = Sampler::new(spec);
        let mut scenario = sampler
            .sample(index, &sampler.columns())
            .map(|d| d.scenario)
            .map_err(|e| format!("sample {index}: {e}"))?;
        self.inline_attached_weights(&mut scenario)
            .map_err(|e| format!("sample {index}: {e}"))?;
        Ok(scenario)
    }

    /// See [`Self::scenario_of`].
    fn inline_attached_weights(&self, scenario: &mut Scenario) -> Result<(), ScenarioError> {
        let Some(path) = scenario
            .controller
            .weights_file()
            .map(str::to_string)
            .filter(|p| !p.starts_with(crate::scenario::BUILTIN_PREFIX))
        else {
            return Ok(());
        };
        let file_name = Path::new(&path).file_name().and_then(|n| n.to_str());
        let Some((_, text)) = self
            .attachments
            .iter()
            .find(|(n, _)| Some(n.as_str()) == file_name)
        else {
            return Ok(());
        };
        let weights = scenario.weights_from_json(text, &path)?;
        scenario.controller.set_initial_weights(weights);
        Ok(())
    }
}
