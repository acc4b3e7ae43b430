//! The mutation-score record of RELIABILITY.md: cargo-mutants' outcome lists (`caught.txt`,
//! `missed.txt`, `timeout.txt`, `unviable.txt`, one mutant per line, as cargo-mutants writes them
//! into `mutants.out/`), counted per source file, with every survivor either judged equivalent
//! (`equivalent.txt`: the mutant's name, ` — `, the reason) or listed as not killed.
//!
//! `docs/results/mutants/` holds the lists of the last run and `MUTANTS.md`, which
//! [`render`] writes from them (`cargo run -p acc-tests --example mutation_table`); a test
//! checks that the committed `MUTANTS.md` is what the committed lists give.

use std::{collections::BTreeMap, fmt::Write as _, fs, io, path::Path};

/// The four outcome lists of one cargo-mutants run, each sorted.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Outcomes {
    /// Mutants a test caught.
    pub caught: Vec<String>,
    /// Mutants every test passed with (survivors).
    pub missed: Vec<String>,
    /// Mutants whose tests ran past the timeout (counted as detected).
    pub timeout: Vec<String>,
    /// Mutants that do not compile (not counted).
    pub unviable: Vec<String>,
}

/// The list files, in [`Outcomes`]' order.
pub const LISTS: [&str; 4] = ["caught.txt", "missed.txt", "timeout.txt", "unviable.txt"];

impl Outcomes {
    /// Reads the four lists from a directory (`mutants.out/` or `docs/results/mutants/`).
    pub fn read(dir: &Path) -> io::Result<Outcomes> {
        let list = |name: &str| -> io::Result<Vec<String>> {
            let text = fs::read_to_string(dir.join(name))
                .map_err(|e| io::Error::new(e.kind(), format!("{}: {e}", dir.join(name).display())))?;
            let mut lines: Vec<String> = text.lines().filter(|l| !l.trim().is_empty()).map(str::to_owned).collect();
            lines.sort();
            Ok(lines)
        };
        Ok(Outcomes {
            caught: list(LISTS[0])?,
            missed: list(LISTS[1])?,
            timeout: list(LISTS[2])?,
            unviable: list(LISTS[3])?,
        })
    }

    /// The lists in [`LISTS`]' order.
    pub fn lists(&self) -> [&[String]; 4] {
        [&self.caught, &self.missed, &self.timeout, &self.unviable]
    }
}

/// One judged survivor: the mutant's name and why no input tells it from the original.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Equivalent {
    /// The mutant, as cargo-mutants names it (`file:line:col: replace … in …`).
    pub mutant: String,
    /// Why it is equivalent.
    pub reason: String,
}

/// Reads `equivalent.txt`: one `mutant — reason` per line; blank lines and `#` comments skipped.
pub fn read_equivalent(path: &Path) -> Result<Vec<Equivalent>, String> {
    let text = fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    text.lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty() && !l.starts_with('#'))
        .map(|(i, l)| {
            let (mutant, reason) = l
                .split_once(" — ")
                .ok_or_else(|| format!("{}:{}: expected `mutant — reason`", path.display(), i + 1))?;
            Ok(Equivalent { mutant: mutant.trim().to_owned(), reason: reason.trim().to_owned() })
        })
        .collect()
}

/// The source file a mutant's name begins with.
fn file_of(mutant: &str) -> &str {
    mutant.split(':').next().unwrap_or(mutant)
}

/// Per-file counts: viable, caught, timed out, missed, unviable.
#[derive(Debug, Clone, Copy, Default)]
struct Counts {
    caught: usize,
    missed: usize,
    timeout: usize,
    unviable: usize,
}

impl Counts {
    fn viable(&self) -> usize {
        self.caught + self.missed + self.timeout
    }
    fn detected(&self) -> usize {
        self.caught + self.timeout
    }
    /// The table's cells after the file: mutants, unviable, viable, caught, timed out, missed,
    /// detected.
    fn cells(&self) -> [String; 7] {
        let n = [self.viable() + self.unviable, self.unviable, self.viable(), self.caught, self.timeout, self.missed];
        let [a, b, c, d, e, f] = n.map(|x| x.to_string());
        [a, b, c, d, e, f, percent(self.detected(), self.viable())]
    }
}

fn percent(part: usize, whole: usize) -> String {
    if whole == 0 { "–".into() } else { format!("{:.1} %", 100.0 * part as f64 / whole as f64) }
}

/// MUTANTS.md from the lists and the judgments. An error names a judgment that matches no
/// survivor (the code moved on: judge the survivors again).
pub fn render(o: &Outcomes, equivalent: &[Equivalent]) -> Result<String, String> {
    if let Some(stale) = equivalent.iter().find(|e| !o.missed.contains(&e.mutant)) {
        return Err(format!("equivalent.txt names `{}`, which is not a survivor of this run", stale.mutant));
    }
    let mut files: BTreeMap<&str, Counts> = BTreeMap::new();
    for (list, field) in o.lists().into_iter().zip(0..) {
        for m in list {
            let c = files.entry(file_of(m)).or_default();
            match field {
                0 => c.caught += 1,
                1 => c.missed += 1,
                2 => c.timeout += 1,
                _ => c.unviable += 1,
            }
        }
    }
    let all = files.values().fold(Counts::default(), |a, c| Counts {
        caught: a.caught + c.caught,
        missed: a.missed + c.missed,
        timeout: a.timeout + c.timeout,
        unviable: a.unviable + c.unviable,
    });
    let is_equivalent = |m: &String| equivalent.iter().any(|e| &e.mutant == m);
    let not_killed: Vec<&String> = o.missed.iter().filter(|m| !is_equivalent(m)).collect();

    let mut s = String::new();
    let w = &mut s;
    let _ = writeln!(w, "# Mutation score of the control path\n");
    let _ = writeln!(
        w,
        "Written by `cargo run -p acc-tests --example mutation_table` (tests/src/mutants.rs) from the \
         outcome lists of one cargo-mutants run, committed beside this file ({}); the run's command is in \
         RELIABILITY.md. A mutant is detected when a test fails or it runs past the timeout; unviable \
         mutants (they do not compile) are not counted.\n",
        LISTS.map(|l| format!("`{l}`")).join(", ")
    );
    let _ = writeln!(w, "| file | mutants | unviable | viable | caught | timed out | missed | detected |");
    let _ = writeln!(w, "|---|---|---|---|---|---|---|---|");
    for (file, c) in &files {
        let _ = writeln!(w, "| `{file}` | {} |", c.cells().join(" | "));
    }
    let bold = all.cells().map(|c| format!("**{c}**"));
    let _ = writeln!(w, "| **all** | {} |\n", bold.join(" | "));
    let _ = writeln!(
        w,
        "Counting the {} survivors judged equivalent below as detected: {}.\n",
        equivalent.len(),
        percent(all.detected() + equivalent.len(), all.viable())
    );
    let _ = writeln!(w, "## Survivors judged equivalent (no input tells them from the original)\n");
    if equivalent.is_empty() {
        let _ = writeln!(w, "None.\n");
    }
    for e in equivalent {
        let _ = writeln!(w, "- `{}`: {}", e.mutant, e.reason);
    }
    if !equivalent.is_empty() {
        let _ = writeln!(w);
    }
    let _ = writeln!(w, "## Survivors not killed\n");
    if not_killed.is_empty() {
        let _ = writeln!(w, "None.");
    }
    for m in &not_killed {
        let _ = writeln!(w, "- `{m}`");
    }
    if !o.timeout.is_empty() {
        let _ = writeln!(w, "\n## Timed out (counted as detected)\n");
        for m in &o.timeout {
            let _ = writeln!(w, "- `{m}`");
        }
    }
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn outcomes() -> Outcomes {
        let v = |xs: &[&str]| xs.iter().map(|x| x.to_string()).collect();
        Outcomes {
            caught: v(&["a.rs:1:1: replace x", "a.rs:2:1: replace y", "b.rs:1:1: replace z"]),
            missed: v(&["a.rs:3:1: replace > with >=", "b.rs:4:1: replace && with ||"]),
            timeout: v(&["b.rs:9:1: replace loop"]),
            unviable: v(&["a.rs:5:1: replace w"]),
        }
    }

    #[test]
    fn counts_each_file_and_lists_the_survivors_by_judgment() {
        let eq = [Equivalent { mutant: "a.rs:3:1: replace > with >=".into(), reason: "same at equality".into() }];
        let md = render(&outcomes(), &eq).unwrap();
        assert!(md.contains("| `a.rs` | 4 | 1 | 3 | 2 | 0 | 1 | 66.7 % |"), "{md}");
        assert!(md.contains("| `b.rs` | 3 | 0 | 3 | 1 | 1 | 1 | 66.7 % |"), "{md}");
        assert!(md.contains("| **all** | **7** | **1** | **6** | **3** | **1** | **2** | **66.7 %** |"), "{md}");
        assert!(md.contains("as detected: 83.3 %"), "{md}");
        assert!(md.contains("- `a.rs:3:1: replace > with >=`: same at equality"), "{md}");
        let not_killed = md.split("## Survivors not killed").nth(1).unwrap();
        assert!(not_killed.contains("b.rs:4:1") && !not_killed.contains("a.rs:3:1"), "{md}");
    }

    #[test]
    fn a_judgment_of_a_mutant_that_did_not_survive_is_an_error() {
        let eq = [Equivalent { mutant: "a.rs:1:1: replace x".into(), reason: "r".into() }];
        assert!(render(&outcomes(), &eq).unwrap_err().contains("not a survivor"));
    }
}
