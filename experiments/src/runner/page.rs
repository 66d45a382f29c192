//! An experiment's report as the page shows it: what `report::write` wrote, its gallery's
//! cards, the page of one or several reports, and where a run's recording is.

use std::path::{Path, PathBuf};

use image::RgbImage;

use super::spec::Experiment;
use super::store::{AttemptRow, Store};
use crate::figures::gallery::Gallery;
use crate::figures::html::{self, Card, Part};

/// An experiment's report as written: its Markdown, plot, records and gallery (for a
/// page of several experiments).
#[derive(Debug)]
pub struct Written {
    pub markdown: String,
    pub plot: RgbImage,
    pub experiment: Experiment,
    pub rows: Vec<AttemptRow>,
    pub gallery: Gallery,
}

impl Written {
    /// The gallery's cards, in record order.
    pub fn cards(&self) -> Vec<Card<'_>> {
        self.gallery
            .shown
            .iter()
            .map(|&i| {
                let r = &self.rows[i];
                Card {
                    experiment: &self.experiment.name,
                    row: r,
                    shot: self.gallery.shots.get(&(r.key.clone(), r.attempt)),
                }
            })
            .collect()
    }

    /// What the page says of the gallery beyond its cards.
    pub fn notes(&self) -> Vec<String> {
        let mut n = Vec::new();
        if self.gallery.left_out > 0 {
            n.push(format!(
                "{}: {} more failed attempts are not shown (--gallery-max).",
                self.experiment.name, self.gallery.left_out
            ));
        }
        n.extend(self.gallery.unpictured.iter().cloned());
        n
    }
}

/// The page of reports `w`, titled `title`; `head` and `tail`: Markdown before and after
/// them (a title, the claims).
pub fn page(title: &str, head: Option<&str>, w: &[Written], tail: Option<&str>) -> anyhow::Result<String> {
    let text = |t: &str| Part { markdown: t.to_string(), plot: None };
    let mut parts: Vec<Part> = head.map(text).into_iter().collect();
    parts.extend(w.iter().map(|x| Part { markdown: x.markdown.clone(), plot: Some(x.plot.clone()) }));
    parts.extend(tail.map(text));
    let cards: Vec<Card> = w.iter().flat_map(Written::cards).collect();
    let notes: Vec<String> = w.iter().flat_map(Written::notes).collect();
    html::page(title, &parts, &cards, &notes)
}

/// The folders database `db`'s runs were recorded into that still hold a recording (one
/// that is gone is said, and its pictures are rendered again).
pub fn recorded_into(db: &Path) -> anyhow::Result<Vec<PathBuf>> {
    let (store, _) = Store::open_read(db)?;
    let mut out = Vec::new();
    for dir in store.recordings()? {
        let has = std::fs::read_dir(&dir)
            .map(|d| d.filter_map(Result::ok).any(|f| f.path().extension().is_some_and(|x| x == "mcap")))
            .unwrap_or(false);
        if has {
            println!("pictures from the recording in {}", dir.display());
            out.push(dir);
        } else {
            println!("the recording in {} is gone: its pictures are rendered again", dir.display());
        }
    }
    Ok(out)
}
