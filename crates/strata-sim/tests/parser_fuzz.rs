//! Fuzzing the URDF and scenario loaders: mutations of the repository's robots and
//! scenarios (byte flips, truncations, deleted tags and lines, numbers replaced by huge,
//! tiny, negative or non-finite values, duplicated and inserted text) and random TOML
//! built from the scenario schema's keys. Every input must load or fail with an error —
//! never panic — within a time bound.

use proptest::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::time::Duration;
use strata_dynamics::{urdf::description_from_urdf_str, Model};
use strata_sim::{campaign, Scenario, EMBEDDED};

/// Longest a single load may take (a debug build on a loaded machine included).
const TIME_BOUND: Duration = Duration::from_secs(20);

const URDFS: &[(&str, &str)] = &[
    (
        "planar6",
        include_str!("../../../robots/planar6/planar6.urdf"),
    ),
    ("tree8", include_str!("../../../robots/tree8/tree8.urdf")),
    (
        "upper_body17",
        include_str!("../../../robots/upper_body17/upper_body17.urdf"),
    ),
];

/// Runs `f` on its own thread; fails the test (with `what` and the input) if it panics
/// or takes longer than [`TIME_BOUND`].
fn no_panic_no_hang<T: Send + 'static>(
    what: &str,
    input: &str,
    f: impl FnOnce() -> T + Send + 'static,
) -> T {
    let (tx, rx) = mpsc::channel();
    let handle = std::thread::spawn(move || {
        let _ = tx.send(f());
    });
    match rx.recv_timeout(TIME_BOUND) {
        Ok(v) => {
            let _ = handle.join();
            v
        }
        Err(mpsc::RecvTimeoutError::Timeout) => {
            panic!("{what}: no answer within {TIME_BOUND:?} for input:\n{input}")
        }
        Err(mpsc::RecvTimeoutError::Disconnected) => {
            let msg = handle
                .join()
                .err()
                .and_then(|e| {
                    e.downcast_ref::<String>()
                        .cloned()
                        .or_else(|| e.downcast_ref::<&str>().map(|s| s.to_string()))
                })
                .unwrap_or_default();
            panic!("{what} panicked ({msg}) on input:\n{input}")
        }
    }
}

/// Replacements for a number.
const NUMBERS: &[&str] = &[
    "NaN",
    "nan",
    "inf",
    "-inf",
    "1e308",
    "-1e308",
    "1e-320",
    "0",
    "-0",
    "-1",
    "1e20",
    "-3.5e9",
    "18446744073709551616",
    "1e400",
    "",
    "0x10",
    "1.",
    ".5",
];

/// Numbers TOML accepts, extreme and not.
const TOML_NUMBERS: &[&str] = &[
    "nan", "inf", "-inf", "1e308", "-1e308", "1e-320", "0", "-0", "-1", "1e20", "-3.5e9", "0x10",
    "0.5", "2", "1e-9",
];

/// One edit of a text.
#[derive(Clone, Debug)]
enum Edit {
    /// Replace the byte at a position.
    Flip(usize, u8),
    /// Cut the text at a position.
    Truncate(usize),
    /// Delete the tag (`<…>`) or line starting after a position.
    DeleteElement(usize),
    /// Replace the number after a position.
    Number(usize, usize),
    /// Copy the line after one position to another.
    Duplicate(usize, usize),
    /// Insert text at a position.
    Insert(usize, String),
}

fn edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        1 => (any::<usize>(), any::<u8>()).prop_map(|(p, b)| Edit::Flip(p, b)),
        1 => any::<usize>().prop_map(Edit::Truncate),
        1 => any::<usize>().prop_map(Edit::DeleteElement),
        3 => (any::<usize>(), 0..NUMBERS.len()).prop_map(|(p, k)| Edit::Number(p, k)),
        1 => (any::<usize>(), any::<usize>()).prop_map(|(a, b)| Edit::Duplicate(a, b)),
        1 => (any::<usize>(), "[<>/=\"\\[\\]{}#a-z0-9 .\\n-]{0,12}").prop_map(|(p, s)| Edit::Insert(p, s)),
    ]
}

/// The index of the character boundary at or before `p % (len + 1)`.
fn at(s: &str, p: usize) -> usize {
    let mut i = p % (s.len() + 1);
    while !s.is_char_boundary(i) {
        i -= 1;
    }
    i
}

/// The text with `e` applied. `xml`: delete tags rather than lines.
fn apply(s: &str, e: &Edit, xml: bool) -> String {
    match e {
        Edit::Flip(p, b) => {
            let mut bytes = s.as_bytes().to_vec();
            if !bytes.is_empty() {
                let i = p % bytes.len();
                bytes[i] = *b;
            }
            String::from_utf8_lossy(&bytes).into_owned()
        }
        Edit::Truncate(p) => s[..at(s, *p)].to_string(),
        Edit::DeleteElement(p) => {
            let i = at(s, *p);
            let (open, close) = if xml { ('<', '>') } else { ('\n', '\n') };
            match s[i..].find(open) {
                Some(a) => {
                    let a = i + a;
                    let b = s[a + 1..].find(close).map_or(s.len(), |b| a + 1 + b + 1);
                    format!("{}{}", &s[..a], &s[b.min(s.len())..])
                }
                None => s.to_string(),
            }
        }
        Edit::Number(p, k) => {
            let i = at(s, *p);
            let Some(a) = s[i..].find(|c: char| c.is_ascii_digit()).map(|a| i + a) else {
                return s.to_string();
            };
            let b = s[a..]
                .find(|c: char| !(c.is_ascii_digit() || c == '.' || c == 'e' || c == '-'))
                .map_or(s.len(), |b| a + b);
            format!("{}{}{}", &s[..a], NUMBERS[*k], &s[b..])
        }
        Edit::Duplicate(a, b) => {
            let i = at(s, *a);
            let line_end = s[i..].find('\n').map_or(s.len(), |e| i + e + 1);
            let line = &s[i..line_end];
            let j = at(s, *b);
            format!("{}{line}{}", &s[..j], &s[j..])
        }
        Edit::Insert(p, t) => {
            let i = at(s, *p);
            format!("{}{t}{}", &s[..i], &s[i..])
        }
    }
}

fn mutated(s: &str, edits: &[Edit], xml: bool) -> String {
    edits.iter().fold(s.to_string(), |t, e| apply(&t, e, xml))
}

/// A model from URDF text, as `Model::from_urdf_file` builds it.
fn load_urdf(xml: String) -> Result<Model, String> {
    description_from_urdf_str(&xml, "fuzz.urdf")
        .and_then(|d| Model::from_description(&d))
        .map_err(|e| e.to_string())
}

/// A scratch directory for one input.
struct Scratch(PathBuf);

impl Scratch {
    fn new(tag: &str) -> Self {
        use std::sync::atomic::{AtomicU64, Ordering};
        static NEXT: AtomicU64 = AtomicU64::new(0);
        let d = std::env::temp_dir().join(format!(
            "strata-fuzz-{}-{tag}-{}",
            std::process::id(),
            NEXT.fetch_add(1, Ordering::Relaxed)
        ));
        std::fs::create_dir_all(&d).unwrap();
        Scratch(d)
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Loads scenario text (relative paths from the repository root).
fn load_scenario(text: String) -> Result<(), String> {
    Scenario::from_toml_str(&text, "fuzz.toml", Some(&repo_root()))
        .map(|_| ())
        .map_err(|e| e.to_string())
}

/// A scenario on the robot at `urdf`: a joint task over all joints, and a position
/// task on the last link, for URDF mutations seen through the whole loader.
fn scenario_on(urdf: &Path) -> String {
    format!(
        "duration = 0.1\n[robot]\nurdf = \"{}\"\n\n[[levels]]\ndamping = 1.0\n\
         [[levels.tasks]]\nkind = \"joints\"\njoints = \"all\"\nstiffness = 10.0\n",
        urdf.display()
    )
}

proptest! {
    // 300 inputs per test (`PROPTEST_CASES=N` for a longer run).
    #![proptest_config(ProptestConfig {
        cases: std::env::var("PROPTEST_CASES").ok().and_then(|s| s.parse().ok()).unwrap_or(300),
        ..ProptestConfig::default()
    })]

    /// Mutated URDFs: parsed and compiled into a model, or an error.
    #[test]
    fn mutated_urdfs_load_or_fail_cleanly(
        which in 0..URDFS.len() + 1,
        seed in 0u64..1000,
        edits in prop::collection::vec(edit(), 1..4),
    ) {
        let base = match URDFS.get(which) {
            Some((_, t)) => t.to_string(),
            None => campaign::generate(seed).urdf,
        };
        let text = mutated(&base, &edits, true);
        let input = text.clone();
        let _ = no_panic_no_hang("URDF loader", &input, move || load_urdf(text).map(|_| ()));
    }

    /// Mutated embedded and campaign scenarios: loaded and validated (controllers built
    /// and evaluated at the initial state), or an error.
    #[test]
    fn mutated_scenarios_load_or_fail_cleanly(
        which in 0..EMBEDDED.len() + 1,
        seed in 0u64..1000,
        edits in prop::collection::vec(edit(), 1..4),
    ) {
        let scratch = Scratch::new("scenario");
        let base = match EMBEDDED.get(which) {
            Some((_, t)) => t.to_string(),
            None => {
                let case = campaign::generate(seed);
                std::fs::write(scratch.0.join(campaign::URDF_FILE), &case.urdf).unwrap();
                case.scenario.replace(
                    &format!("\"{}\"", campaign::URDF_FILE),
                    &format!("\"{}\"", scratch.0.join(campaign::URDF_FILE).display()),
                )
            }
        };
        let text = mutated(&base, &edits, false);
        let input = text.clone();
        let _ = no_panic_no_hang("scenario loader", &input, move || load_scenario(text));
    }

    /// Mutated URDFs through a scenario: the mass-matrix check and the controller's
    /// construction on whatever model the mutation leaves.
    #[test]
    fn scenarios_on_mutated_urdfs_load_or_fail_cleanly(
        which in 0..URDFS.len(),
        edits in prop::collection::vec(edit(), 1..4),
    ) {
        let scratch = Scratch::new("urdf");
        let path = scratch.0.join("robot.urdf");
        std::fs::write(&path, mutated(URDFS[which].1, &edits, true)).unwrap();
        let text = scenario_on(&path);
        let input = std::fs::read_to_string(&path).unwrap_or_default();
        let _ = no_panic_no_hang("scenario loader on a mutated URDF", &input, move || {
            load_scenario(text)
        });
    }

    /// Random TOML from the schema's vocabulary, on the built-in robot.
    #[test]
    fn random_toml_loads_or_fails_cleanly(text in random_scenario()) {
        let input = text.clone();
        let _ = no_panic_no_hang("scenario loader", &input, move || load_scenario(text));
    }
}

/// A TOML number, often extreme.
fn number() -> BoxedStrategy<String> {
    prop_oneof![
        prop::sample::select(TOML_NUMBERS.to_vec()).prop_map(|s| s.to_string()),
        (-1e3f64..1e3).prop_map(|x| format!("{x:?}")),
        (0f64..2.0).prop_map(|x| format!("{x:?}")),
    ]
    .boxed()
}

/// A string from the schema's words (and a few it does not know).
fn word() -> BoxedStrategy<String> {
    prop::sample::select(vec![
        "all",
        "tcp",
        "joint3",
        "joint9",
        "x",
        "y",
        "z",
        "rx",
        "rz",
        "w",
        "below",
        "above",
        "hard",
        "smooth",
        "classical",
        "local",
        "global",
        "sampled",
        "continuous",
        "",
        "link2",
    ])
    .prop_map(|s| format!("\"{s}\""))
    .boxed()
}

fn array(item: BoxedStrategy<String>, max: usize) -> BoxedStrategy<String> {
    prop::collection::vec(item, 0..max)
        .prop_map(|v| format!("[{}]", v.join(", ")))
        .boxed()
}

/// A gain: a number, a diagonal, a matrix, a damping ratio or a unilateral spring.
fn gain() -> BoxedStrategy<String> {
    prop_oneof![
        3 => number(),
        1 => array(number(), 7),
        1 => array(array(number(), 4), 4),
        1 => number().prop_map(|x| format!("{{ ratio = {x} }}")),
        1 => (number(), number(), word())
            .prop_map(|(k, b, a)| format!("{{ k = {k}, bound = {b}, active = {a} }}")),
    ]
    .boxed()
}

/// A value of the type the schema gives `key` (its content random), and now and then one
/// of another type.
fn value_for(key: &'static str) -> BoxedStrategy<String> {
    let typed = match key {
        "substeps" | "log_every" | "level" | "task" => {
            prop::sample::select(vec!["0", "1", "2", "3", "7", "100000000000"])
                .prop_map(|s| s.to_string())
                .boxed()
        }
        "mode" => pick(&["sampled", "continuous"]),
        "kind" => pick(&["hard", "smooth"]),
        "active" => pick(&["below", "above", "left"]),
        "name" | "frame" => word(),
        "controllers" | "axes" | "rows" => array(word(), 4),
        "joints" => prop_oneof![word(), array(word(), 5)].boxed(),
        "stiffness" | "damping" => gain(),
        "tank" => (number(), number(), number())
            .prop_map(|(a, b, c)| format!("{{ initial = {a}, max = {b}, min = {c} }}"))
            .boxed(),
        "target_rotation" => array(array(number(), 4), 4),
        "target" => prop_oneof![array(number(), 10), array(array(number(), 4), 4)].boxed(),
        "q" | "qd" => array(number(), 9),
        "force" | "moment" | "gravity" => array(number(), 5),
        "locks" => (word(), number())
            .prop_map(|(j, x)| format!("{{ {j} = {x} }}"))
            .boxed(),
        "joint_torques" => prop_oneof![
            array(number(), 8),
            (word(), number()).prop_map(|(j, x)| format!("{{ {j} = {x} }}")),
        ]
        .boxed(),
        "wall" => (array(number(), 4), array(number(), 4), number(), number())
            .prop_map(|(p, n, k, d)| {
                format!("{{ point = {p}, normal = {n}, stiffness = {k}, damping = {d} }}")
            })
            .boxed(),
        _ => number(),
    };
    prop_oneof![30 => typed, 1 => word()].boxed()
}

/// `s` one time in five, else nothing.
fn rarely(s: BoxedStrategy<String>) -> BoxedStrategy<String> {
    prop_oneof![4 => Just(String::new()), 1 => s].boxed()
}

/// One of `words`, quoted.
fn pick(words: &[&'static str]) -> BoxedStrategy<String> {
    prop::sample::select(words.to_vec())
        .prop_map(|s| format!("\"{s}\""))
        .boxed()
}

/// `key = value` lines for some of `keys`, each at most once.
fn entries(keys: Vec<&'static str>, max: usize) -> BoxedStrategy<String> {
    prop::collection::vec(prop::sample::select(keys), 0..max)
        .prop_flat_map(|ks| {
            let mut seen = std::collections::BTreeSet::new();
            let ks: Vec<&'static str> = ks.into_iter().filter(|k| seen.insert(*k)).collect();
            let vals: Vec<BoxedStrategy<String>> = ks.iter().map(|k| value_for(k)).collect();
            (Just(ks), vals)
        })
        .prop_map(|(ks, vs)| {
            ks.iter()
                .zip(vs)
                .map(|(k, v)| format!("{k} = {v}\n"))
                .collect()
        })
        .boxed()
}

/// A random scenario: random top-level keys, `[robot]` (built-in or the tree8 URDF),
/// `[rates]`, `[clutch]`, `[global_tank]`, `[initial]`, levels of random tasks, and
/// random set-points and loads; every value of the schema's type most of the time, so
/// that validation, not only the schema, sees them.
fn random_scenario() -> impl Strategy<Value = String> {
    let top = entries(
        vec![
            "mode",
            "controllers",
            "residual_damping",
            "rank_tol",
            "name",
        ],
        5,
    );
    let robot = prop_oneof![
        Just("builtin = \"paper-planar6\"\n".to_string()),
        Just("urdf = \"robots/tree8/tree8.urdf\"\n".to_string()),
    ];
    let task = (
        prop::sample::select(vec![
            "position",
            "orientation",
            "pose",
            "joints",
            "joint_sum",
            "manipulability",
        ]),
        entries(
            vec![
                "frame",
                "axes",
                "rows",
                "joints",
                "stiffness",
                "rotational_stiffness",
                "target",
                "target_rotation",
            ],
            6,
        ),
    )
        .prop_map(|(k, e)| format!("[[levels.tasks]]\nkind = \"{k}\"\n{e}"));
    let level = (
        value_for("damping"),
        entries(vec!["drift_gain", "tank", "name"], 3),
        prop::collection::vec(task, 1..3),
    )
        .prop_map(|(d, e, t)| format!("\n[[levels]]\ndamping = {d}\n{e}{}", t.join("")));
    // A section with its required keys and some optional ones.
    let section =
        |name: &'static str, required: &'static [&'static str], keys: Vec<&'static str>| {
            let req: Vec<BoxedStrategy<String>> = required
                .iter()
                .map(|k| {
                    value_for(k)
                        .prop_map(move |v| format!("{k} = {v}\n"))
                        .boxed()
                })
                .collect();
            (req, entries(keys, 5)).prop_map(move |(r, e)| format!("\n{name}\n{}{e}", r.join("")))
        };
    (
        (top, robot, rarely(entries(vec!["locks", "gravity"], 2))),
        section("[rates]", &[], vec!["control", "substeps", "log_every"]),
        section("[clutch]", &[], vec!["kind", "band"]),
        section("[global_tank]", &["max", "min"], vec!["initial"]),
        rarely(section("[initial]", &[], vec!["q", "qd"]).boxed()),
        prop::collection::vec(level, 1..4),
        prop::collection::vec(section("[[setpoints]]", &["time", "level", "target"], vec!["task"]), 0..2),
        prop::collection::vec(
            section(
                "[[external]]",
                &["start", "end"],
                vec!["ramp", "frame", "force", "moment", "joint_torques", "wall"],
            ),
            0..2,
        ),
    )
        .prop_map(|((top, robot, extra), rates, clutch, tank, initial, levels, sp, ext)| {
            format!(
                "duration = 1.0\n{top}\n[robot]\n{robot}{extra}{rates}{clutch}{tank}{initial}{}{}{}",
                levels.join(""),
                sp.join(""),
                ext.join("")
            )
        })
}
