//! The variable table of a declaration as Markdown, and a check that a document's generated
//! section holds exactly it: the interface documents of a project then cannot disagree with
//! the modelDescription the binary serves.

use std::fmt::Write as _;
use std::path::Path;

use crate::Declaration;

impl<M> Declaration<M> {
    /// One row per variable, in modelDescription order: name, causality, variability, type,
    /// start, unit (display unit), min, max, description.
    pub fn markdown_table(&self) -> String {
        let cell = |s: &str| s.replace('|', "\\|").replace('\n', " ");
        let mut t = String::from(
            "| name | causality | variability | type | start | unit | min | max | description |\n\
             |---|---|---|---|---|---|---|---|---|\n",
        );
        for v in self.variables() {
            let unit = match (v.unit(), v.display_unit()) {
                (Some(u), Some(d)) => format!("{u} ({d})"),
                (Some(u), None) => u.to_string(),
                _ => String::new(),
            };
            let (lo, hi) = v.range_text();
            let _ = writeln!(
                t,
                "| `{}` | {} | {} | {} | {} | {} | {} | {} | {} |",
                v.name(),
                v.causality(),
                v.variability(),
                v.type_label(),
                v.start_text().unwrap_or_default(),
                unit,
                lo.unwrap_or_default(),
                hi.unwrap_or_default(),
                cell(v.description().unwrap_or_default()),
            );
        }
        t
    }
}

/// Where a generated section of a Markdown document starts and ends: the lines
/// `<!-- BEGIN generated: {name} -->` and `<!-- END generated: {name} -->`.
fn markers(name: &str) -> (String, String) {
    (
        format!("<!-- BEGIN generated: {name} -->"),
        format!("<!-- END generated: {name} -->"),
    )
}

/// Checks that the section `name` of the Markdown file `path` is exactly `content`; with
/// `update`, rewrites the section instead (the rest of the file is kept). The error says what
/// differs and how to regenerate.
pub fn sync_generated_section(
    path: &Path,
    name: &str,
    content: &str,
    update: bool,
) -> Result<(), String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let (begin, end) = markers(name);
    let (Some(b), Some(e)) = (text.find(&begin), text.find(&end)) else {
        return Err(format!(
            "{}: no section between '{begin}' and '{end}'",
            path.display()
        ));
    };
    let inner_start = b + begin.len();
    if e < inner_start {
        return Err(format!(
            "{}: '{end}' comes before '{begin}'",
            path.display()
        ));
    }
    let wanted = format!("\n{content}");
    let current = &text[inner_start..e];
    if current == wanted {
        return Ok(());
    }
    if update {
        let new = format!("{}{wanted}{}", &text[..inner_start], &text[e..]);
        return std::fs::write(path, new).map_err(|e| format!("{}: {e}", path.display()));
    }
    let first_diff = current
        .lines()
        .zip(wanted.lines())
        .find(|(a, b)| a != b)
        .map_or_else(
            || {
                format!(
                    "{} lines in the document, {} declared",
                    current.lines().count(),
                    wanted.lines().count()
                )
            },
            |(a, b)| format!("document: {a}\ndeclared: {b}"),
        );
    Err(format!(
        "{}: the section '{name}' disagrees with the declaration:\n{first_diff}\n\
         (regenerate it with UPDATE_DOCS=1)",
        path.display()
    ))
}
