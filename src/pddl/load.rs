//! One-call loading: read, parse and check a domain (and problem) file, with diagnostics
//! already rendered as `file:line:col` + snippet, for the CLI and every other consumer.

use super::ast::{Domain, Problem, Span};
use super::check::{check_domain, check_problem};
use super::error::{ErrorKind, PddlError};
use super::parser::{parse_domain, parse_problem};
use std::path::{Path, PathBuf};

/// Why loading failed.
#[derive(Debug, thiserror::Error)]
pub enum LoadError {
    /// A file could not be read at all.
    #[error("cannot read {}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// The files were read but have errors; `rendered` holds every diagnostic, rendered.
    #[error("{rendered}")]
    Invalid {
        rendered: String,
        /// The diagnostics with the file each belongs to.
        diagnostics: Vec<(PathBuf, PddlError)>,
    },
}

impl LoadError {
    /// The number of diagnostics (0 for I/O errors).
    pub fn diagnostic_count(&self) -> usize {
        match self {
            LoadError::Io { .. } => 0,
            LoadError::Invalid { diagnostics, .. } => diagnostics.len(),
        }
    }
}

/// A file's text; bytes that are not UTF-8 become a lexical error at their offset.
pub struct SourceFile {
    pub path: PathBuf,
    /// The text (lossily decoded when the file is not UTF-8, for rendering).
    pub text: String,
    /// Set when the file is not valid UTF-8.
    pub encoding_error: Option<PddlError>,
}

impl SourceFile {
    /// Reads `path`.
    pub fn read(path: &Path) -> Result<SourceFile, LoadError> {
        let bytes = crate::pddl::input::read_capped(path)
            .map_err(|source| LoadError::Io { path: path.to_path_buf(), source })?;
        Ok(SourceFile::from_bytes(path, bytes))
    }

    /// Wraps bytes already in memory.
    pub fn from_bytes(path: &Path, bytes: Vec<u8>) -> SourceFile {
        match String::from_utf8(bytes) {
            Ok(text) => SourceFile { path: path.to_path_buf(), text, encoding_error: None },
            Err(e) => {
                let at = e.utf8_error().valid_up_to();
                let byte = e.as_bytes().get(at).copied().unwrap_or(0);
                let text = String::from_utf8_lossy(e.as_bytes()).into_owned();
                // Lossy decoding keeps the valid prefix byte for byte, so `at` is still right.
                let err = PddlError::new(
                    ErrorKind::Lexical,
                    format!("invalid UTF-8: unexpected byte 0x{byte:02x} (is this a binary file?)"),
                    Span::new(at, at + 1),
                );
                SourceFile { path: path.to_path_buf(), text, encoding_error: Some(err) }
            }
        }
    }

    fn display_name(&self) -> String {
        self.path.display().to_string()
    }
}

/// Collects diagnostics per file and renders them.
#[derive(Default)]
struct Report {
    rendered: String,
    diagnostics: Vec<(PathBuf, PddlError)>,
}

impl Report {
    fn add(&mut self, file: &SourceFile, errors: Vec<PddlError>) {
        for e in errors {
            self.rendered.push_str(&e.render(&file.display_name(), &file.text));
            self.diagnostics.push((file.path.clone(), e));
        }
    }

    fn finish<T>(self, value: Option<T>) -> Result<T, LoadError> {
        match value {
            Some(v) if self.diagnostics.is_empty() => Ok(v),
            _ => Err(LoadError::Invalid { rendered: self.rendered, diagnostics: self.diagnostics }),
        }
    }
}

fn parse_domain_file(file: &SourceFile, report: &mut Report) -> Option<Domain> {
    if let Some(e) = &file.encoding_error {
        report.add(file, vec![e.clone()]);
        return None;
    }
    match parse_domain(&file.text) {
        Ok(d) => {
            if let Err(es) = check_domain(&d) {
                report.add(file, es);
            }
            Some(d)
        }
        Err(e) => {
            report.add(file, vec![e]);
            None
        }
    }
}

fn parse_problem_file(
    file: &SourceFile,
    domain: Option<&Domain>,
    report: &mut Report,
) -> Option<Problem> {
    if let Some(e) = &file.encoding_error {
        report.add(file, vec![e.clone()]);
        return None;
    }
    match parse_problem(&file.text) {
        Ok(p) => {
            if let Some(d) = domain {
                if let Err(es) = check_problem(d, &p) {
                    report.add(file, es);
                }
            }
            Some(p)
        }
        Err(e) => {
            report.add(file, vec![e]);
            None
        }
    }
}

/// Reads, parses and checks a domain file.
pub fn load_domain(domain_path: &Path) -> Result<Domain, LoadError> {
    let file = SourceFile::read(domain_path)?;
    let mut report = Report::default();
    let d = parse_domain_file(&file, &mut report);
    report.finish(d)
}

/// Reads, parses and checks a domain and a problem file. All diagnostics of both files are
/// reported together (the problem is checked only when the domain parses).
pub fn load_files(domain_path: &Path, problem_path: &Path) -> Result<(Domain, Problem), LoadError> {
    let dfile = SourceFile::read(domain_path)?;
    let pfile = SourceFile::read(problem_path)?;
    load_sources(&dfile, &pfile)
}

/// Like [`load_files`], for text already in memory.
pub fn load_sources(
    domain: &SourceFile,
    problem: &SourceFile,
) -> Result<(Domain, Problem), LoadError> {
    let mut report = Report::default();
    let d = parse_domain_file(domain, &mut report);
    let p = parse_problem_file(problem, d.as_ref(), &mut report);
    report.finish(d.zip(p))
}
