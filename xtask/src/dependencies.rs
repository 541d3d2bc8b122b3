//! The firmware crates' dependency list in `docs/dependencies.md`, checked
//! against `cargo tree` (a test; the docs are written by hand).

#[cfg(test)]
mod tests {
    use std::collections::BTreeSet;
    use std::process::Command;

    /// The crates `cargo tree` lists for the firmware crates on Cortex-M4F
    /// (normal dependencies; the workspace's own crates left out).
    fn tree() -> BTreeSet<String> {
        let out = Command::new(env!("CARGO"))
            .current_dir(crate::repo::root())
            .args(["tree", "-e", "normal", "--target", "thumbv7em-none-eabihf", "--prefix", "none", "--format", "{p}"])
            .args(["-p", "mdn-core", "-p", "ualfd-controller", "-p", "ualfd-capi"])
            .output()
            .expect("cargo tree runs");
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        String::from_utf8_lossy(&out.stdout)
            .lines()
            .filter(|l| !l.contains("(/") && !l.trim().is_empty())
            .filter_map(|l| l.split_whitespace().next().map(str::to_string))
            .collect()
    }

    /// The crates the docs list: the first `name` of each bullet, and every
    /// `name` of the paragraph that starts "Build-time only".
    fn documented() -> BTreeSet<String> {
        let text = std::fs::read_to_string(crate::repo::root().join("docs/dependencies.md")).unwrap();
        let section = text.split("## What the firmware links").nth(1).unwrap();
        let ticked = |line: &str| -> Vec<String> { line.split('`').skip(1).step_by(2).map(str::to_string).collect() };
        let mut names = BTreeSet::new();
        for para in section.split("\n\n") {
            if para.starts_with("Build-time only") {
                names.extend(ticked(para));
            }
        }
        for line in section.lines().filter(|l| l.starts_with("- `")) {
            names.extend(ticked(line).into_iter().take(1));
        }
        names
    }

    #[test]
    fn firmware_dependencies_are_the_documented_ones() {
        let (tree, docs) = (tree(), documented());
        assert!(tree.contains("salty") && tree.contains("libm"), "{tree:?}");
        assert_eq!(tree, docs, "docs/dependencies.md lists other crates than cargo tree");
    }
}
