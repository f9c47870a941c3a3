//! Positioned surveys from the simulator, in the layouts loggers export: the sites and the
//! truths the positioned tests judge by, and a tiny OGC WKT reader to check `.prj` files with.

use fluxmap::io::positioned::write::{PositionedLayout, positioned_text};
use fluxmap::sim::field::Dipole;
use fluxmap::sim::positioned::{PositionedSpec, simulate_positioned};
use std::path::{Path, PathBuf};

/// The top sensor's height above the depth plane in every positioned site, m (pass it as
/// `--sensor-height` for depths below ground).
pub const TOP_HEIGHT_M: f64 = 0.8;

/// Three compact sources (x, y, depth below ground, moment), away from the edges and from each
/// other, on a 21-line × 30 m site.
pub const THREE: [(f64, f64, f64, f64); 3] = [
    (5.5, 10.0, 1.0, 2.0),
    (14.3, 20.5, 1.2, 4.0),
    (9.0, 25.0, 0.8, 1.0),
];

/// The simulator's positioned site: 21 zig-zag lines 1 m apart, 30 m long, raw field
/// ≈ 45,460 nT, the given sources and stagger.
pub fn site(targets: &[(f64, f64, f64, f64)], stagger_m: f64, seed: u64) -> PositionedSpec {
    PositionedSpec {
        targets: targets
            .iter()
            .map(|&(x, y, d, m)| Dipole::new(x, y, d, m).expect("a valid target"))
            .collect(),
        stagger_m,
        seed,
        top_height_m: TOP_HEIGHT_M,
        bottom_height_m: TOP_HEIGHT_M - 0.5,
        ..PositionedSpec::default()
    }
}

/// The site's file text in a layout.
pub fn text(spec: &PositionedSpec, layout: PositionedLayout) -> String {
    positioned_text(
        &simulate_positioned(spec).expect("a valid site"),
        layout,
        0.5,
    )
}

/// Writes the site into `dir` as `name`; its path.
pub fn write(dir: &Path, name: &str, spec: &PositionedSpec, layout: PositionedLayout) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text(spec, layout)).expect("write the site");
    p
}

/// A tab-separated export (the Geometrics layout's text) as a spreadsheet writes it to CSV
/// with `,` between the fields: with `decimal_comma`, as a European locale does, every decimal
/// with a comma and quoted (`"45460,745"`, whole numbers bare); else the same data with points,
/// unquoted. The byte-order mark is left out.
pub fn as_csv(tab_text: &str, decimal_comma: bool) -> String {
    rewritten(tab_text, ",", |f| {
        if decimal_comma && f.contains('.') {
            format!("\"{}\"", f.replace('.', ","))
        } else {
            f.to_string()
        }
    })
}

/// The same export as a European spreadsheet writes it with `;` between the fields and a
/// decimal comma in every decimal, unquoted (`0,000;0,300;45460,745`).
pub fn as_semicolon_csv(tab_text: &str) -> String {
    rewritten(tab_text, ";", |f| f.replace('.', ","))
}

/// The tab-separated text's header as it is and each data row's fields through `field`,
/// joined by `sep`; the byte-order mark left out.
fn rewritten(tab_text: &str, sep: &str, field: impl Fn(&str) -> String) -> String {
    let mut out = String::with_capacity(tab_text.len() + tab_text.len() / 4);
    for (k, line) in tab_text.trim_start_matches('\u{feff}').lines().enumerate() {
        let fields: Vec<String> = line
            .split('\t')
            .map(|f| if k > 0 { field(f) } else { f.to_string() })
            .collect();
        out.push_str(&fields.join(sep));
        out.push('\n');
    }
    out
}

/// The simulator's own command line for a site (the `simulate survey --positioned` writer).
pub fn simulate_args(
    layout: &str,
    targets: &[(f64, f64, f64, f64)],
    stagger_m: f64,
    seed: u64,
    out: &str,
) -> Vec<String> {
    let mut a: Vec<String> = format!(
        "simulate survey --sensor generic --positioned {layout} --field 45460 --strips 21 --spacing 1 --length 30 --sensor-height {TOP_HEIGHT_M} --seed {seed} --stagger {stagger_m}"
    )
    .split_whitespace()
    .map(String::from)
    .collect();
    for (x, y, d, m) in targets {
        a.push("--target".into());
        a.push(format!("{x},{y},{d},{m}"));
    }
    a.push("-o".into());
    a.push(out.into());
    a
}

/// A node of OGC WKT 1: `NAME[arg, arg, …]`, args quoted strings, numbers, bare words or nodes.
#[derive(Debug, Clone, PartialEq)]
pub enum Wkt {
    Node(String, Vec<Wkt>),
    Text(String),
    Number(f64),
    Word(String),
}

impl Wkt {
    /// Parses a whole WKT string (panics on anything malformed: it is a test's check).
    pub fn parse(s: &str) -> Wkt {
        let b: Vec<char> = s.trim().chars().collect();
        let mut i = 0;
        let w = parse_node(&b, &mut i);
        assert_eq!(i, b.len(), "trailing text after the WKT at {i}: {s}");
        w
    }

    pub fn name(&self) -> &str {
        match self {
            Wkt::Node(n, _) => n,
            _ => "",
        }
    }

    /// The first child node named `name`, depth first.
    pub fn find(&self, name: &str) -> Option<&Wkt> {
        let Wkt::Node(_, args) = self else {
            return None;
        };
        for a in args {
            if a.name() == name {
                return Some(a);
            }
            if let Some(f) = a.find(name) {
                return Some(f);
            }
        }
        None
    }

    /// `PARAMETER["name", value]` among the children.
    pub fn parameter(&self, name: &str) -> Option<f64> {
        let Wkt::Node(_, args) = self else {
            return None;
        };
        args.iter().find_map(|a| match a {
            Wkt::Node(n, v) if n == "PARAMETER" => match (&v[0], &v[1]) {
                (Wkt::Text(t), Wkt::Number(x)) if t == name => Some(*x),
                _ => None,
            },
            _ => None,
        })
    }

    pub fn text(&self, k: usize) -> Option<&str> {
        match self {
            Wkt::Node(_, a) => match a.get(k) {
                Some(Wkt::Text(t)) => Some(t),
                _ => None,
            },
            _ => None,
        }
    }
}

fn parse_node(b: &[char], i: &mut usize) -> Wkt {
    let start = *i;
    while *i < b.len() && (b[*i].is_ascii_alphanumeric() || b[*i] == '_') {
        *i += 1;
    }
    let name: String = b[start..*i].iter().collect();
    assert!(!name.is_empty(), "a WKT keyword expected at {start}");
    if *i >= b.len() || b[*i] != '[' {
        return Wkt::Word(name);
    }
    *i += 1;
    let mut args = Vec::new();
    loop {
        let c = b[*i];
        if c == '"' {
            let s = *i + 1;
            *i = s;
            while b[*i] != '"' {
                *i += 1;
            }
            args.push(Wkt::Text(b[s..*i].iter().collect()));
            *i += 1;
        } else if c == '-' || c.is_ascii_digit() {
            let s = *i;
            while *i < b.len()
                && (b[*i] == '-'
                    || b[*i] == '.'
                    || b[*i] == 'e'
                    || b[*i] == '+'
                    || b[*i].is_ascii_digit())
            {
                *i += 1;
            }
            let t: String = b[s..*i].iter().collect();
            args.push(Wkt::Number(
                t.parse().unwrap_or_else(|_| panic!("a number: {t}")),
            ));
        } else {
            args.push(parse_node(b, i));
        }
        match b[*i] {
            ',' => *i += 1,
            ']' => {
                *i += 1;
                return Wkt::Node(name, args);
            }
            c => panic!("',' or ']' expected at {}, got {c:?}", *i),
        }
    }
}
