//! `cargo xtask house`: the plan of the house, read from the manifests.
//!
//! Every crate of the repository (the workspace members and the crates kept
//! out of it: the Cortex-M harness, the integrator's example, the panic
//! check and the fuzz targets) with its in-repository dependencies, from
//! `cargo metadata`. A crate's floor is one above the highest floor it
//! builds on (normal dependencies only; a crate without one is on floor 0),
//! so an arrow always points down. Writes `docs/house.png` and prints the
//! "who depends on whom" table the README shows (a test checks the
//! README's copy).

use anyhow::{anyhow, Context, Result};
use plotters::prelude::*;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

/// The crates outside the workspace, by manifest folder.
const OUTSIDE: [&str; 6] =
    ["qemu-cortex-m", "examples/ecu-firmware", "examples/golden-check", "panic-check", "fuzz", "python"];

/// One crate of the house.
#[derive(Clone, Debug, PartialEq)]
pub struct Crate {
    /// The package name.
    pub name: String,
    /// Its folder, relative to the repository root.
    pub folder: String,
    /// The in-repository packages it depends on to build (normal and build
    /// dependencies).
    pub uses: Vec<String>,
    /// The in-repository packages its tests and benchmarks add.
    pub dev_uses: Vec<String>,
}

/// Every crate, from `cargo metadata` of the workspace and of each crate
/// outside it, sorted by name.
///
/// # Errors
/// `cargo metadata` fails or prints something that is not its JSON.
pub fn crates(root: &Path) -> Result<Vec<Crate>> {
    let mut all: BTreeMap<String, Crate> = BTreeMap::new();
    let manifests: Vec<PathBuf> = std::iter::once(root.join("Cargo.toml"))
        .chain(OUTSIDE.iter().map(|d| root.join(d).join("Cargo.toml")))
        .collect();
    for m in &manifests {
        for c in metadata(root, m)? {
            all.entry(c.name.clone()).or_insert(c);
        }
    }
    let names: Vec<String> = all.keys().cloned().collect();
    let mut out: Vec<Crate> = all.into_values().collect();
    for c in &mut out {
        c.uses.retain(|d| names.contains(d));
        c.dev_uses.retain(|d| names.contains(d) && !c.uses.contains(d));
    }
    Ok(out)
}

/// The packages of one manifest's workspace with their path dependencies.
fn metadata(root: &Path, manifest: &Path) -> Result<Vec<Crate>> {
    let o = Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()))
        .args(["metadata", "--no-deps", "--format-version", "1", "--offline", "--manifest-path"])
        .arg(manifest)
        .output()
        .with_context(|| format!("cannot run cargo metadata for {}", manifest.display()))?;
    if !o.status.success() {
        return Err(anyhow!("cargo metadata {}: {}", manifest.display(), String::from_utf8_lossy(&o.stderr)));
    }
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).context("cargo metadata's JSON")?;
    let packages = v["packages"].as_array().ok_or_else(|| anyhow!("cargo metadata: no packages"))?;
    let text = |x: &serde_json::Value| x.as_str().unwrap_or_default().to_string();
    packages
        .iter()
        .map(|p| {
            let manifest = PathBuf::from(text(&p["manifest_path"]));
            let folder = manifest.parent().and_then(|d| d.strip_prefix(root).ok()).map_or_else(
                || Err(anyhow!("{} is outside the repository", manifest.display())),
                |d| Ok(d.display().to_string()),
            )?;
            let deps = p["dependencies"].as_array().cloned().unwrap_or_default();
            let of_kind = |dev: bool| -> Vec<String> {
                let mut v: Vec<String> = deps
                    .iter()
                    .filter(|d| d["path"].is_string() && (d["kind"].as_str() == Some("dev")) == dev)
                    .map(|d| text(&d["name"]))
                    .collect();
                v.sort();
                v.dedup();
                v
            };
            Ok(Crate { name: text(&p["name"]), folder, uses: of_kind(false), dev_uses: of_kind(true) })
        })
        .collect()
}

/// Each crate's floor: 0 without an in-repository dependency, else one
/// above its highest dependency.
///
/// # Errors
/// A dependency cycle (cargo refuses one, so this means a bad reading).
pub fn floors(crates: &[Crate]) -> Result<BTreeMap<String, usize>> {
    let mut floor: BTreeMap<String, usize> = BTreeMap::new();
    while floor.len() < crates.len() {
        let before = floor.len();
        for c in crates {
            if floor.contains_key(&c.name) {
                continue;
            }
            let below: Option<Vec<usize>> = c.uses.iter().map(|d| floor.get(d).copied()).collect();
            if let Some(below) = below {
                floor.insert(c.name.clone(), below.iter().map(|f| f + 1).max().unwrap_or(0));
            }
        }
        if floor.len() == before {
            return Err(anyhow!("a dependency cycle among the crates without a floor"));
        }
    }
    Ok(floor)
}

/// The README's table: per crate, bottom floor first, who uses it (to
/// build, or for tests only in brackets).
pub fn table(crates: &[Crate], floor: &BTreeMap<String, usize>) -> String {
    let mut order: Vec<&Crate> = crates.iter().collect();
    order.sort_by_key(|c| (floor[&c.name], c.name.clone()));
    let width = order.iter().map(|c| c.name.len()).max().unwrap_or(0);
    let mut s = String::new();
    for c in order {
        let users: Vec<String> = crates
            .iter()
            .filter_map(|u| match (u.uses.contains(&c.name), u.dev_uses.contains(&c.name)) {
                (true, _) => Some(u.name.clone()),
                (false, true) => Some(format!("({})", u.name)),
                _ => None,
            })
            .collect();
        if !users.is_empty() {
            s += &format!("{:width$}  ◄── {}\n", c.name, users.join(", "));
        }
    }
    s
}

/// The edges the picture draws: each crate's dependencies that it does not
/// also reach through another of them (the transitive reduction; the
/// table keeps every edge).
pub fn direct_edges(crates: &[Crate]) -> Vec<(String, String)> {
    let uses = |n: &str| crates.iter().find(|c| c.name == n).map_or(&[][..], |c| &c.uses[..]);
    let reaches = |from: &str, to: &str| {
        let mut stack: Vec<&str> = vec![from];
        let mut seen: Vec<&str> = Vec::new();
        while let Some(n) = stack.pop() {
            for d in uses(n) {
                if d == to {
                    return true;
                }
                if !seen.contains(&d.as_str()) {
                    seen.push(d);
                    stack.push(d);
                }
            }
        }
        false
    };
    let mut edges = Vec::new();
    for c in crates {
        for d in &c.uses {
            if !c.uses.iter().any(|other| other != d && reaches(other, d)) {
                edges.push((c.name.clone(), d.clone()));
            }
        }
    }
    edges
}

/// Draws the house to `path`: one row per floor, floor 0 at the bottom, a
/// box per crate (package and folder) and a line from each crate down to
/// each crate it builds on directly ([`direct_edges`]). Within a floor the
/// crates stand in the order of their dependencies' mean position (fewer
/// crossings).
///
/// # Errors
/// The canvas cannot be drawn or written.
pub fn draw(crates: &[Crate], floor: &BTreeMap<String, usize>, path: &Path) -> Result<()> {
    let top = floor.values().copied().max().unwrap_or(0);
    let (w, row_h, box_w, box_h) = (1500i32, 120i32, 200i32, 50i32);
    let h = row_h * (top as i32 + 1) + 60;
    let edges = direct_edges(crates);
    let mut at: BTreeMap<String, (i32, i32)> = BTreeMap::new();
    for f in 0..=top {
        let mut row: Vec<(f64, &Crate)> = crates
            .iter()
            .filter(|c| floor[&c.name] == f)
            .map(|c| {
                let xs: Vec<f64> = edges
                    .iter()
                    .filter(|e| e.0 == c.name)
                    .filter_map(|e| at.get(&e.1))
                    .map(|p| f64::from(p.0))
                    .collect();
                (if xs.is_empty() { 0.0 } else { xs.iter().sum::<f64>() / xs.len() as f64 }, c)
            })
            .collect();
        row.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.name.cmp(&b.1.name)));
        let gap = (w - row.len() as i32 * box_w) / (row.len() as i32 + 1);
        let y = h - 30 - row_h * (f as i32 + 1) + (row_h - box_h) / 2 + 10;
        for (i, (_, c)) in row.iter().enumerate() {
            at.insert(c.name.clone(), (gap + i as i32 * (box_w + gap), y));
        }
    }
    let root = mdn_train::figure::canvas(path, (w as u32, h as u32))?;
    let err = |e: DrawingAreaErrorKind<_>| anyhow!("drawing {}: {e}", path.display());
    root.fill(&WHITE).map_err(err)?;
    root.draw(&Text::new(
        "The house: crates by floor; a line goes down from a crate to each crate it builds on directly",
        (12, 8),
        ("sans-serif", 20).into_font(),
    ))
    .map_err(err)?;
    for f in 0..=top {
        let y = h - 30 - row_h * (f as i32 + 1) + row_h / 2;
        root.draw(&Text::new(format!("floor {f}"), (6, y), ("sans-serif", 14).into_font().color(&BLACK.mix(0.6))))
            .map_err(err)?;
    }
    // Boxes first, then the lines over them (a line that passes a box on
    // its way down is seen to pass it), a dot where it arrives, then names.
    for c in crates {
        let (x, y) = at[&c.name];
        root.draw(&Rectangle::new([(x, y), (x + box_w, y + box_h)], RGBColor(235, 242, 250).filled())).map_err(err)?;
        root.draw(&Rectangle::new([(x, y), (x + box_w, y + box_h)], BLACK.stroke_width(1))).map_err(err)?;
    }
    for (from, to) in &edges {
        let ((x, y), (dx, dy)) = (at[from], at[to]);
        let (a, b) = ((x + box_w / 2, y + box_h), (dx + box_w / 2, dy));
        root.draw(&PathElement::new(vec![a, b], BLUE.mix(0.45).stroke_width(2))).map_err(err)?;
        root.draw(&Circle::new(b, 5, BLUE.mix(0.8).filled())).map_err(err)?;
    }
    for c in crates {
        let (x, y) = at[&c.name];
        root.draw(&Text::new(c.name.clone(), (x + 8, y + 6), ("sans-serif", 17).into_font())).map_err(err)?;
        root.draw(&Text::new(
            format!("{}/", c.folder),
            (x + 8, y + 28),
            ("sans-serif", 13).into_font().color(&BLACK.mix(0.6)),
        ))
        .map_err(err)?;
    }
    root.present().map_err(err)?;
    Ok(())
}

/// `cargo xtask house`: writes docs/house.png and prints the table, then
/// checks every crate for import circles and for children that stand on
/// their root ([`crate::imports`]).
///
/// # Errors
/// See [`crates`], [`floors`] and [`draw`]; a crate with an import circle or
/// a root item its children import.
pub fn run() -> Result<()> {
    let root = crate::repo::root();
    let crates = crates(&root)?;
    let floor = floors(&crates)?;
    let png = root.join("docs/house.png");
    draw(&crates, &floor, &png)?;
    print!("{}", table(&crates, &floor));
    eprintln!(
        "wrote {} ({} crates on {} floors)",
        png.display(),
        crates.len(),
        floor.values().max().map_or(0, |f| f + 1)
    );
    for c in &crates {
        let src = root.join(&c.folder).join("src");
        if !src.is_dir() {
            continue;
        }
        let circles = crate::imports::circles(&src)?;
        let on_root = crate::imports::root_items_imported(&src)?;
        if !circles.is_empty() || !on_root.is_empty() {
            return Err(anyhow!("{}: import circles {circles:?}, root items its modules import {on_root:?}", c.name));
        }
    }
    eprintln!("no crate has an import circle, and no crate root is imported for more than re-exports");
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_readme_shows_the_houses_table_as_the_manifests_say() {
        let root = crate::repo::root();
        let crates = crates(&root).unwrap();
        let t = table(&crates, &floors(&crates).unwrap());
        let readme = std::fs::read_to_string(root.join("README.md")).unwrap();
        assert!(readme.contains(&t), "README.md's architecture table is stale; `cargo xtask house` prints:\n{t}");
    }

    #[test]
    fn a_crate_stands_one_floor_above_what_it_builds_on() {
        let c = |name: &str, uses: &[&str]| Crate {
            name: name.into(),
            folder: name.into(),
            uses: uses.iter().map(|s| s.to_string()).collect(),
            dev_uses: vec![],
        };
        let house = [c("top", &["mid", "core"]), c("mid", &["core"]), c("core", &[])];
        let f = floors(&house).unwrap();
        assert_eq!((f["core"], f["mid"], f["top"]), (0, 1, 2));
        assert!(floors(&[c("a", &["b"]), c("b", &["a"])]).is_err(), "a cycle has no floors");
        // top reaches core through mid: the picture draws only top→mid→core.
        let e = direct_edges(&house);
        assert_eq!(e, vec![("top".to_string(), "mid".to_string()), ("mid".to_string(), "core".to_string())]);
    }
}
