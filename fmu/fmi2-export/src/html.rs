//! `documentation/index.html` of an FMU, generated from its declaration.

use std::fmt::Write;

use model_description::SimpleTypeKind;

use crate::declaration::Declaration;

/// Escapes text for HTML element content and attribute values.
pub(crate) fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            _ => out.push(c),
        }
    }
    out
}

/// The sampling semantics every FMU of this crate has (also in the crate documentation).
pub(crate) const SAMPLING_SEMANTICS_HTML: &str = "<p>At each communication point <i>t<sub>k</sub></i> \
the master sets the inputs (and tunable parameters), then calls <code>fmi2DoStep(t<sub>k</sub>, h)</code>, \
which computes from the inputs as set at <i>t<sub>k</sub></i>, held constant over the step \
(no input interpolation). The outputs read after the step are the values at \
<i>t<sub>k</sub> + h</i>; those read after <code>fmi2ExitInitializationMode</code> and before the \
first step are the values at the start time. A discrete-time model that samples its inputs at \
<i>t<sub>k</sub></i> shows, right after <code>fmi2DoStep(t<sub>k</sub>, h)</code>, what it \
computed from them.</p>\n<p>A step that would pass the stop time given to \
<code>fmi2SetupExperiment</code> is not taken: it returns <code>fmi2Discard</code>, with \
<code>fmi2Terminated</code> true and <code>fmi2LastSuccessfulTime</code> at its start. \
<code>currentCommunicationPoint</code> must equal the FMU's time within a relative tolerance \
of 1e-9.</p>\n";

/// The page's style. No fixed width anywhere: the text column follows the window (up to a
/// readable measure), tables take the page's width and wrap inside their cells (long names,
/// long numbers and code too), and code blocks wrap their lines, so that a normal window never
/// scrolls sideways.
pub(crate) const PAGE_CSS: &str = "\
body { font-family: sans-serif; line-height: 1.4; max-width: 75em; margin: 1em auto; padding: 0 1em; }
table { border-collapse: collapse; width: 100%; }
th, td { border: 1px solid #999; padding: 0.2em 0.4em; text-align: left; vertical-align: top; \
overflow-wrap: anywhere; word-break: break-word; }
th { background: #eee; }
table.variables { font-size: 0.9em; }
code { overflow-wrap: anywhere; word-break: break-word; }
pre { white-space: pre-wrap; overflow-wrap: anywhere; background: #f6f6f6; padding: 0.5em; }
";

fn opt(s: Option<&str>) -> String {
    s.map(escape).unwrap_or_default()
}

impl<M> Declaration<M> {
    /// A self-contained HTML page: the model, its variables (name, causality, variability,
    /// type, start, unit, range, value reference, description), units, enumerations, log
    /// categories, default experiment, the sampling semantics, and `usage_html`, an HTML
    /// fragment written by the model crate (inserted as given).
    pub fn documentation_html(&self, usage_html: &str) -> String {
        let mut h = String::new();
        let name = escape(self.model_name());
        let _ = write!(
            h,
            "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
             <meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n\
             <title>{name}</title>\n<style>\n{PAGE_CSS}</style>\n</head>\n<body>\n<h1>{name}</h1>\n"
        );
        if let Some(d) = self.description() {
            let _ = writeln!(h, "<p>{}</p>", escape(d));
        }
        let caps = self.capabilities();
        let _ = write!(
            h,
            "<p>FMI 2.0 co-simulation FMU. modelIdentifier <code>{}</code>, GUID <code>{}</code>.</p>\n\
             <ul>\n<li>canHandleVariableCommunicationStepSize: {}</li>\n\
             <li>canGetAndSetFMUstate: {}</li>\n<li>canSerializeFMUstate: {}</li>\n\
             <li>no input interpolation, no output or directional derivatives, no asynchronous steps</li>\n</ul>\n",
            escape(self.model_identifier()),
            escape(self.guid()),
            caps.can_handle_variable_communication_step_size,
            caps.can_get_and_set_fmu_state,
            caps.can_serialize_fmu_state,
        );
        h.push_str("<h2>Usage</h2>\n");
        h.push_str(usage_html);
        h.push_str("\n<h2>Sampling semantics</h2>\n");
        h.push_str(SAMPLING_SEMANTICS_HTML);
        if let Some(e) = self.default_experiment() {
            let f = |x: Option<f64>| x.map_or("-".to_string(), |v| v.to_string());
            let _ = writeln!(
                h,
                "<h2>Default experiment</h2>\n<p>start {} s, stop {} s, step {} s</p>",
                f(e.start_time),
                f(e.stop_time),
                f(e.step_size)
            );
        }
        // Eight columns (unit with its display unit, min and max as one range) so that the
        // table fits a normal window; the description column takes what is left and wraps.
        h.push_str(
            "<h2>Variables</h2>\n<table class=\"variables\">\n<tr><th>name</th><th>causality, \
             variability</th><th>type</th><th>start</th><th>unit (display)</th><th>range</th>\
             <th>value reference</th><th>description</th></tr>\n",
        );
        for v in self.variables() {
            let (lo, hi) = v.range_text();
            let range = match (lo, hi) {
                (None, None) => String::new(),
                (lo, hi) => format!(
                    "[{}, {}]",
                    lo.as_deref().map_or("-inf".to_string(), escape),
                    hi.as_deref().map_or("inf".to_string(), escape)
                ),
            };
            let unit = match (v.unit(), v.display_unit()) {
                (Some(u), Some(d)) => format!("{} ({})", escape(u), escape(d)),
                (u, _) => opt(u),
            };
            let _ = writeln!(
                h,
                "<tr><td><code>{}</code></td><td>{}, {}</td><td>{}</td><td>{}</td><td>{}</td>\
                 <td>{}</td><td>{}</td><td>{}</td></tr>",
                escape(v.name()),
                v.causality(),
                v.variability(),
                escape(&v.type_label()),
                opt(v.start_text().as_deref()),
                unit,
                range,
                v.value_reference(),
                opt(v.description()),
            );
        }
        h.push_str("</table>\n");
        if !self.units().is_empty() {
            h.push_str("<h2>Units</h2>\n<table>\n<tr><th>unit</th><th>display units (display = factor &times; value + offset)</th></tr>\n");
            for u in self.units() {
                let du: Vec<String> = u
                    .display_units
                    .iter()
                    .map(|d| {
                        format!(
                            "{} (factor {}, offset {})",
                            escape(&d.name),
                            d.factor,
                            d.offset
                        )
                    })
                    .collect();
                let _ = writeln!(
                    h,
                    "<tr><td><code>{}</code></td><td>{}</td></tr>",
                    escape(&u.name),
                    du.join(", ")
                );
            }
            h.push_str("</table>\n");
        }
        for t in self.type_definitions() {
            if let SimpleTypeKind::Enumeration { items, .. } = &t.kind {
                let _ = writeln!(h, "<h2>Enumeration <code>{}</code></h2>", escape(&t.name));
                if let Some(d) = &t.description {
                    let _ = writeln!(h, "<p>{}</p>", escape(d));
                }
                h.push_str("<table>\n<tr><th>value</th><th>name</th><th>description</th></tr>\n");
                for i in items {
                    let _ = writeln!(
                        h,
                        "<tr><td>{}</td><td><code>{}</code></td><td>{}</td></tr>",
                        i.value,
                        escape(&i.name),
                        opt(i.description.as_deref())
                    );
                }
                h.push_str("</table>\n");
            }
        }
        h.push_str("<h2>Log categories</h2>\n<ul>\n");
        for c in self.log_categories() {
            let _ = writeln!(
                h,
                "<li><code>{}</code>: {}</li>",
                escape(&c.name),
                opt(c.description.as_deref())
            );
        }
        h.push_str("</ul>\n</body>\n</html>\n");
        h
    }
}
