//! `report.html`: one self-contained page (no network, no outside script: images are data
//! URIs, the one script and the styles are inline, and the page's own security policy
//! forbids loading anything else): the report's text and tables as `report.md` has them
//! (the same lines, so the same figures), each experiment's plot, and a gallery of
//! attempts ([`super::gallery`]) filterable by experiment, method, category, lighting and
//! outcome.

use std::collections::BTreeSet;
use std::fmt::Write as _;
use std::io::Cursor;

use base64::Engine as _;
use image::RgbImage;

use super::shot::{CROP_M, NO_READING, Shot};
use crate::runner::store::AttemptRow;

/// JPEG quality of the colour pictures (depth pictures are PNG: flat greys compress well).
const JPEG_QUALITY: u8 = 85;

/// One part of the page: Markdown as the report writes it, and the plot under its table.
#[derive(Debug)]
pub struct Part {
    pub markdown: String,
    pub plot: Option<RgbImage>,
}

/// One attempt of the gallery.
#[derive(Debug)]
pub struct Card<'a> {
    pub experiment: &'a str,
    pub row: &'a AttemptRow,
    pub shot: Option<&'a Shot>,
}

fn esc(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            '\'' => o.push_str("&#39;"),
            c => o.push(c),
        }
    }
    o
}

fn data_uri(img: &RgbImage, jpeg: bool) -> anyhow::Result<String> {
    let mut bytes = Vec::new();
    let mime = if jpeg {
        image::codecs::jpeg::JpegEncoder::new_with_quality(&mut bytes, JPEG_QUALITY).encode_image(img)?;
        "image/jpeg"
    } else {
        img.write_to(&mut Cursor::new(&mut bytes), image::ImageFormat::Png)?;
        "image/png"
    };
    Ok(format!("data:{mime};base64,{}", base64::engine::general_purpose::STANDARD.encode(bytes)))
}

/// The cells of a Markdown table row (`| a | b |`).
fn table_cells(line: &str) -> Vec<&str> {
    let inner = line.trim().trim_start_matches('|').trim_end_matches('|');
    inner.split('|').map(str::trim).collect()
}

/// The report's Markdown as HTML: headings, paragraphs, list items and tables (the
/// report's own Markdown only: no inline markup, every character escaped).
pub fn markdown(md: &str, plot: Option<&RgbImage>) -> anyhow::Result<String> {
    let mut o = String::new();
    let mut rows: Vec<Vec<&str>> = Vec::new();
    let mut list = false;
    let flush = |o: &mut String, rows: &mut Vec<Vec<&str>>| {
        if rows.is_empty() {
            return;
        }
        o.push_str("<table class=\"results\">\n<thead><tr>");
        for c in &rows[0] {
            let _ = write!(o, "<th>{}</th>", esc(c));
        }
        o.push_str("</tr></thead>\n<tbody>\n");
        for r in rows.iter().skip(1) {
            o.push_str("<tr>");
            for c in r {
                let _ = write!(o, "<td>{}</td>", esc(c));
            }
            o.push_str("</tr>\n");
        }
        o.push_str("</tbody></table>\n");
        rows.clear();
    };
    let mut plotted = false;
    for line in md.lines() {
        let t = line.trim();
        if t.starts_with('|') {
            // The separator row under the header carries no figure.
            if !t.chars().all(|c| matches!(c, '|' | '-' | ' ' | ':')) {
                rows.push(table_cells(t));
            }
            continue;
        }
        let had_table = !rows.is_empty();
        flush(&mut o, &mut rows);
        if had_table && let (Some(p), false) = (plot, plotted) {
            let _ = writeln!(o, "<img class=\"plot\" alt=\"success per category\" src=\"{}\">", data_uri(p, false)?);
            plotted = true;
        }
        if list && !t.starts_with("- ") {
            o.push_str("</ul>\n");
            list = false;
        }
        if t.is_empty() {
            continue;
        }
        let level = t.chars().take_while(|c| *c == '#').count();
        if level > 0 && t[level..].starts_with(' ') {
            let _ = writeln!(o, "<h{l}>{}</h{l}>", esc(t[level..].trim()), l = level.min(6));
        } else if let Some(item) = t.strip_prefix("- ") {
            if !list {
                o.push_str("<ul>\n");
                list = true;
            }
            let _ = writeln!(o, "<li>{}</li>", esc(item));
        } else {
            let _ = writeln!(o, "<p>{}</p>", esc(t));
        }
    }
    flush(&mut o, &mut rows);
    if list {
        o.push_str("</ul>\n");
    }
    Ok(o)
}

fn category(set: &str) -> &str {
    set.trim_start_matches("test-")
}

/// A card's element id: experiment, trial and attempt.
pub fn card_id(experiment: &str, r: &AttemptRow) -> String {
    let k = &r.key;
    let raw = format!("a-{experiment}-{}-{}-{}-{}-{}", k.method, k.set, k.lighting, k.trial, r.attempt);
    raw.chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' || c == '_' { c } else { '_' }).collect()
}

fn card(c: &Card) -> anyhow::Result<String> {
    let r = c.row;
    let outcome = if r.success { "held" } else { "failed" };
    let mut o = String::new();
    let _ = write!(
        o,
        "<figure class=\"card {outcome}\" id=\"{}\"{}>\n<div class=\"pics\">",
        card_id(c.experiment, r),
        FACETS.iter().map(|f| format!(" data-{f}=\"{}\"", esc(&facet(c, f)))).collect::<String>()
    );
    match c.shot {
        Some(s) => {
            let _ = write!(
                o,
                "<img class=\"colour\" alt=\"colour\" src=\"{}\"><img class=\"depth\" alt=\"depth\" src=\"{}\">",
                data_uri(&s.colour, true)?,
                data_uri(&s.depth, false)?
            );
        }
        None => o.push_str("<p class=\"nopic\">no picture (the notes above say why)</p>"),
    }
    let object = r.held_object.as_deref().or(r.target.as_deref()).map_or(String::new(), |o| format!(" · {}", esc(o)));
    let p = r.predicted.map_or("-".into(), |p| format!("{p:.2}"));
    let why =
        if r.success { format!("held {}", r.held_object.as_deref().unwrap_or("an object")) } else { r.reason.clone() };
    let whole = if c.shot.is_some_and(|s| s.whole) { "; the whole frame (no grasp)" } else { "" };
    let _ = write!(
        o,
        "</div>\n<figcaption><b>{}</b> · {} · {} · {}<br>trial {} attempt {} · p {}{}<br><span class=\"reason\">{}</span>\
         <br><small>{} · seed {}{}</small></figcaption>\n</figure>\n",
        esc(&r.key.method),
        esc(category(&r.key.set)),
        esc(&r.key.lighting),
        outcome,
        r.key.trial,
        r.attempt,
        p,
        object,
        esc(&why),
        c.shot.map_or("", |s| s.source.as_str()),
        r.seed,
        whole
    );
    Ok(o)
}

const STYLE: &str = "body{font-family:sans-serif;margin:2em;max-width:1400px;color:#222}
table.results{border-collapse:collapse;font-size:13px;margin:1em 0}
table.results th,table.results td{border:1px solid #ccc;padding:3px 6px;text-align:right}
table.results th{background:#f0f0f0}
img.plot{display:block;margin:1em 0;border:1px solid #ddd}
#filters select{margin-right:1em}
#gallery{display:flex;flex-wrap:wrap;gap:10px}
.card{margin:0;border:2px solid #ccc;padding:4px;width:264px;font-size:12px}
.card.failed{border-color:#e88}.card.held{border-color:#8c8}
.pics img{width:128px;height:128px;image-rendering:pixelated;margin-right:2px}
.nopic{height:128px;color:#888}
.swatch{display:inline-block;width:10px;height:10px;vertical-align:middle}";

const SCRIPT: &str = "(function(){
const selects=Array.from(document.querySelectorAll('select[data-filter]'));
const cards=Array.from(document.querySelectorAll('#gallery .card'));
function apply(){let shown=0;for(const c of cards){const ok=selects.every(s=>s.value===''||c.dataset[s.dataset.filter]===s.value);c.hidden=!ok;if(ok)shown++;}
document.getElementById('shown').textContent=String(shown);}
for(const s of selects)s.addEventListener('change',apply);
apply();})();";

/// What the gallery filters by, each a `data-` attribute of every card.
const FACETS: [&str; 5] = ["experiment", "method", "category", "lighting", "outcome"];

/// A card's value of one of the [`FACETS`].
fn facet(c: &Card, attr: &str) -> String {
    match attr {
        "experiment" => c.experiment.to_string(),
        "method" => c.row.key.method.clone(),
        "category" => category(&c.row.key.set).to_string(),
        "lighting" => c.row.key.lighting.clone(),
        _ => if c.row.success { "held" } else { "failed" }.to_string(),
    }
}

/// The whole page.
pub fn page(title: &str, parts: &[Part], cards: &[Card], notes: &[String]) -> anyhow::Result<String> {
    let mut o = String::new();
    let _ = write!(
        o,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
         <meta http-equiv=\"Content-Security-Policy\" content=\"default-src 'none'; img-src data:; \
         style-src 'unsafe-inline'; script-src 'unsafe-inline'\">\n<title>{}</title>\n<style>{STYLE}</style>\n</head>\n<body>\n",
        esc(title)
    );
    for p in parts {
        o.push_str(&markdown(&p.markdown, p.plot.as_ref())?);
    }
    let failed = cards.iter().filter(|c| !c.row.success).count();
    let _ = write!(
        o,
        "<h2>Attempts</h2>\n<p>Every failed attempt ({failed}) and a sample of the successful ones ({}): the colour \
         and the depth the method saw, {:.2} m of table around the grasp (the whole frame where there was none), the \
         grasp drawn: the closing axis across the open jaws, green where an object was held, red where not. Depth: \
         near light, far dark, <span class=\"swatch\" style=\"background:rgb({},{},{})\"></span> no reading.</p>\n",
        cards.len() - failed,
        CROP_M,
        NO_READING[0],
        NO_READING[1],
        NO_READING[2]
    );
    for n in notes {
        let _ = writeln!(o, "<p>{}</p>", esc(n));
    }
    o.push_str("<div id=\"filters\">\n");
    for attr in FACETS {
        let values: BTreeSet<String> = cards.iter().map(|c| facet(c, attr)).collect();
        let _ = write!(
            o,
            "<label>{attr} <select data-filter=\"{attr}\" id=\"filter-{attr}\"><option value=\"\">all</option>"
        );
        for v in &values {
            let _ = write!(o, "<option value=\"{0}\">{0}</option>", esc(v));
        }
        o.push_str("</select></label>\n");
    }
    let _ = writeln!(o, "<span>showing <b id=\"shown\">{}</b> of {}</span>\n</div>", cards.len(), cards.len());
    o.push_str("<div id=\"gallery\">\n");
    for c in cards {
        o.push_str(&card(c)?);
    }
    let _ = write!(o, "</div>\n<script>{SCRIPT}</script>\n</body>\n</html>\n");
    Ok(o)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_reports_markdown_becomes_headings_paragraphs_lists_and_tables_with_every_cell_kept() {
        let md = "# isolated\n\nProtocol <x> & more.\n\n| method | success | paper |\n| --- | --- | --- |\n\
                  | fc-gqcnn | 0.75 ± 0.25 | 0.40 ± 0.08 |\n\nThey differ.\n- a shadow grasp\n";
        let plot = RgbImage::new(4, 4);
        let h = markdown(md, Some(&plot)).expect("html");
        assert!(h.contains("<h1>isolated</h1>") && h.contains("<p>Protocol &lt;x&gt; &amp; more.</p>"), "{h}");
        assert!(h.contains("<th>method</th><th>success</th><th>paper</th>"), "{h}");
        assert!(h.contains("<tr><td>fc-gqcnn</td><td>0.75 ± 0.25</td><td>0.40 ± 0.08</td></tr>"), "{h}");
        assert!(!h.contains("---"), "the separator row is no figure");
        // The plot sits right under its table, before the text after it.
        let (table, plot_at, after) = (
            h.find("</table>").expect("t"),
            h.find("img class=\"plot\"").expect("p"),
            h.find("They differ").expect("a"),
        );
        assert!(table < plot_at && plot_at < after);
        assert!(h.contains("<ul>\n<li>a shadow grasp</li>\n</ul>"), "{h}");
    }

    #[test]
    fn the_page_loads_nothing_from_outside_and_every_card_carries_its_filters() {
        let key = crate::runner::protocol::TrialKey {
            method: "rgb-st".into(),
            set: "test-transparent".into(),
            lighting: "standard".into(),
            trial: 2,
        };
        let row = AttemptRow {
            seed: 7,
            target: Some("glass \"tall\"".into()),
            predicted: Some(0.61),
            reason: "not held".into(),
            ..AttemptRow::bare(key, 1, false)
        };
        let cards = [Card { experiment: "iso", row: &row, shot: None }];
        let h = page("t", &[], &cards, &[]).expect("page");
        assert!(h.contains("default-src 'none'; img-src data:"), "a security policy that forbids loading");
        assert!(!h.contains("http://") && !h.contains("https://") && !h.contains("src=\"/"), "no outside address");
        assert!(h.contains(
            "id=\"a-iso-rgb-st-test-transparent-standard-2-1\" data-experiment=\"iso\" data-method=\"rgb-st\" \
             data-category=\"transparent\" data-lighting=\"standard\" data-outcome=\"failed\""
        ));
        assert!(h.contains("p 0.61 · glass &quot;tall&quot;") && h.contains("not held"), "{h}");
        assert!(
            h.contains("<option value=\"failed\">failed</option>") && h.contains("showing <b id=\"shown\">1</b> of 1")
        );
    }
}
