//! The one reader of a problem request, for the HTTP API and the CLI alike: JSON bytes in, a
//! validated `Problem` and its `Options` out, or every fault found, each at its JSON pointer.
//!
//! The body is read in one streaming pass (no `serde_json::Value` tree, so a large distance
//! matrix costs what its numbers cost). A value of the wrong kind, a missing or unknown field, a
//! field given twice: each is recorded where it is found and reading goes on, with a stand-in
//! value in its place, so one answer lists every fault rather than the first. Then come the
//! rules a JSON Schema cannot say: the size caps, the coordinate bound, the option ranges, ids
//! that collide, and the distance's fit to the nodes. A rule is not checked on a value that is
//! already at fault, so one mistake is reported once.

use std::collections::HashSet;
use std::fmt;
use std::sync::Arc;
use std::time::Duration;

use serde::de::{self, DeserializeSeed, Deserializer, IgnoredAny, MapAccess, SeqAccess, Visitor};

use super::problem::OptionsDto;
use super::problem::{AgentDto, AlgorithmDto, DistanceDto, EndDto, EndWord, Id, ModeDto};
use super::problem::{ProblemDto, TaskDto, UnassignedPolicyDto};
use crate::config::{DEFAULT_MAX_AGENTS, DEFAULT_MAX_TABLE_BYTES, DEFAULT_MAX_TASKS};
use mtsp_solver::metric::obstacles::{table_bytes, Obstacles};
use mtsp_solver::{Agent, AgentSpec, Algorithm, Distance, End, Fleet, Matrix, Options, Place};
use mtsp_solver::{FieldError, FieldPath, Problem, ProblemError};
use mtsp_solver::{Task, TaskSpec, UnassignedPolicy};

/// The most candidate depots a task may have; more only slows the search.
pub const MAX_NEIGHBORS: u64 = 1000;

/// The largest improvement budget in iterations: hours of work, far past any stall.
pub const MAX_ITERATIONS: u64 = 1_000_000_000;

/// The longest time limit a problem may ask for, in seconds (about 31 years: a sanity bound;
/// a server cuts jobs off far sooner, at its `MTSP_MAX_TIME_LIMIT_S`).
pub const MAX_TIME_LIMIT_S: f64 = 1e9;

/// The largest coordinate or distance accepted: beyond it sums of distances lose all
/// precision (and may overflow), so such a problem is refused rather than solved badly.
pub const MAX_COORDINATE: f64 = 1e12;

/// At most this many faults are reported for one body: a huge bad body gets a useful answer,
/// not a huge one.
pub const MAX_ERRORS: usize = 100;

/// The size caps a body is decoded under. The server takes them from its settings; the CLI
/// uses the same defaults.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Caps {
    pub max_agents: usize,
    pub max_tasks: usize,
    /// The largest distance table an obstacle problem may need, in bytes.
    pub max_table_bytes: u64,
}

impl Default for Caps {
    fn default() -> Caps {
        Caps {
            max_agents: DEFAULT_MAX_AGENTS,
            max_tasks: DEFAULT_MAX_TASKS,
            max_table_bytes: DEFAULT_MAX_TABLE_BYTES,
        }
    }
}

/// A valid problem and the options it asked for.
#[derive(Clone, Debug)]
pub struct Decoded {
    pub problem: Problem,
    pub options: Options,
    /// Evaluate mode only: the plan to measure (per agent, task indices in visiting order),
    /// `agents[].route` set aside from the problem, which then carries no route.
    pub plan: Option<Vec<Vec<usize>>>,
}

/// Why a body is not a problem: either it is not JSON at all, or it is JSON that does not
/// describe a valid problem (with every offending field named, up to `MAX_ERRORS`).
#[derive(Debug, thiserror::Error)]
pub enum DecodeError {
    #[error("malformed JSON: {0}")]
    Syntax(String),
    #[error("{0}")]
    Invalid(ProblemError),
}

/// Decodes and validates a problem body under `caps`: the single entry point for the API, the
/// CLI and the fuzz targets.
pub fn decode(body: &[u8], caps: &Caps) -> Result<Decoded, DecodeError> {
    let (dto, faults) = read(body)?;
    validate(dto, faults, caps).map_err(DecodeError::Invalid)
}

/// `decode` in `mode`, whatever the body's `options.mode` says (`mtsp solve --evaluate`).
pub fn decode_in(body: &[u8], caps: &Caps, mode: ModeDto) -> Result<Decoded, DecodeError> {
    let (mut dto, faults) = read(body)?;
    dto.options.get_or_insert_with(OptionsDto::default).mode = Some(mode);
    validate(dto, faults, caps).map_err(DecodeError::Invalid)
}

/// Reads the body's structure, recording every structural fault.
fn read(body: &[u8]) -> Result<(ProblemDto, Faults), DecodeError> {
    let mut faults = Faults::default();
    let mut de = serde_json::Deserializer::from_slice(body);
    let dto = Read {
        cx: &mut faults,
        at: &At::Root,
        shape: Root,
    }
    .deserialize(&mut de)
    .and_then(|dto| de.end().map(|()| dto))
    .map_err(|e| DecodeError::Syntax(e.to_string()))?;
    let dto = match dto {
        Some(dto) => dto,
        None => {
            faults.wrong(&At::Root, Root::EXPECTED, "null");
            Root::placeholder()
        }
    };
    Ok((dto, faults))
}

/// The faults found so far, at most `MAX_ERRORS`.
#[derive(Default)]
struct Faults(Vec<FieldError>);

impl Faults {
    fn push(&mut self, path: FieldPath, message: impl Into<String>) {
        if self.0.len() < MAX_ERRORS {
            self.0.push(FieldError::new(path, message));
        }
    }

    fn wrong(&mut self, at: &At<'_>, expected: &str, found: &str) {
        self.push(at.path(), format!("expected {expected}, found {found}"));
    }

    /// Returns true if a fault was recorded at `path` or around it (a fault at `/agents/1`
    /// covers `/agents/1/id`) or inside it.
    fn covers(&self, path: &FieldPath) -> bool {
        self.0
            .iter()
            .any(|f| f.path.contains(path) || path.contains(&f.path))
    }

    fn any_under(&self, key: &'static str) -> bool {
        self.covers(&FieldPath::new().key(key))
    }
}

/// Where the value being read is, as a chain of stack frames: a `FieldPath` is built only
/// when there is a fault to report.
enum At<'p> {
    Root,
    Key(&'p At<'p>, &'static str),
    Index(&'p At<'p>, usize),
}

impl At<'_> {
    fn path(&self) -> FieldPath {
        match self {
            At::Root => FieldPath::new(),
            At::Key(up, k) => up.path().key(*k),
            At::Index(up, i) => up.path().index(*i),
        }
    }
}

/// A JSON number, as the parser gave it.
#[derive(Clone, Copy)]
enum Num {
    U(u64),
    I(i64),
    F(f64),
}

impl Num {
    fn as_f64(self) -> f64 {
        match self {
            Num::U(n) => n as f64,
            Num::I(n) => n as f64,
            Num::F(n) => n,
        }
    }
}

impl fmt::Display for Num {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Num::U(n) => write!(f, "{n}"),
            Num::I(n) => write!(f, "{n}"),
            Num::F(n) => write!(f, "{n}"),
        }
    }
}

/// How a string is shown in a message: quoted, and cut short if long.
fn found_string(s: &str) -> String {
    const SHOWN: usize = 40;
    match s.char_indices().nth(SHOWN) {
        Some((cut, _)) => format!("the string {:?}…", &s[..cut]),
        None => format!("the string {s:?}"),
    }
}

/// What one value must be: how to take each kind of JSON value, and what stands in for it when
/// it is at fault. Every kind the shape does not take is a fault that names what was found.
trait Shape: Sized {
    type Out;
    /// For messages: "expected a number, found …".
    const EXPECTED: &'static str;

    fn placeholder() -> Self::Out;

    fn number(self, cx: &mut Faults, at: &At<'_>, n: Num) -> Self::Out {
        cx.wrong(at, Self::EXPECTED, &n.to_string());
        Self::placeholder()
    }

    fn string(self, cx: &mut Faults, at: &At<'_>, s: &str) -> Self::Out {
        cx.wrong(at, Self::EXPECTED, &found_string(s));
        Self::placeholder()
    }

    fn boolean(self, cx: &mut Faults, at: &At<'_>, v: bool) -> Self::Out {
        cx.wrong(at, Self::EXPECTED, &v.to_string());
        Self::placeholder()
    }

    fn seq<'de, A: SeqAccess<'de>>(
        self,
        cx: &mut Faults,
        at: &At<'_>,
        mut a: A,
    ) -> Result<Self::Out, A::Error> {
        while a.next_element::<IgnoredAny>()?.is_some() {}
        cx.wrong(at, Self::EXPECTED, "an array");
        Ok(Self::placeholder())
    }

    fn map<'de, A: MapAccess<'de>>(
        self,
        cx: &mut Faults,
        at: &At<'_>,
        mut a: A,
    ) -> Result<Self::Out, A::Error> {
        while a.next_entry::<IgnoredAny, IgnoredAny>()?.is_some() {}
        cx.wrong(at, Self::EXPECTED, "an object");
        Ok(Self::placeholder())
    }
}

/// Reads one value of shape `S` at `at`. `None` is JSON `null`, which an optional field takes
/// as absent and a required one as a fault.
struct Read<'a, 'p, S> {
    cx: &'a mut Faults,
    at: &'p At<'p>,
    shape: S,
}

impl<'a, 'p, S: Shape> Read<'a, 'p, S> {
    fn new(cx: &'a mut Faults, at: &'p At<'p>, shape: S) -> Self {
        Read { cx, at, shape }
    }
}

impl<'de, S: Shape> DeserializeSeed<'de> for Read<'_, '_, S> {
    type Value = Option<S::Out>;

    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<Self::Value, D::Error> {
        d.deserialize_any(self)
    }
}

impl<'de, S: Shape> Visitor<'de> for Read<'_, '_, S> {
    type Value = Option<S::Out>;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str(S::EXPECTED)
    }

    fn visit_bool<E: de::Error>(self, v: bool) -> Result<Self::Value, E> {
        Ok(Some(self.shape.boolean(self.cx, self.at, v)))
    }

    fn visit_u64<E: de::Error>(self, v: u64) -> Result<Self::Value, E> {
        Ok(Some(self.shape.number(self.cx, self.at, Num::U(v))))
    }

    fn visit_i64<E: de::Error>(self, v: i64) -> Result<Self::Value, E> {
        Ok(Some(self.shape.number(self.cx, self.at, Num::I(v))))
    }

    fn visit_f64<E: de::Error>(self, v: f64) -> Result<Self::Value, E> {
        Ok(Some(self.shape.number(self.cx, self.at, Num::F(v))))
    }

    fn visit_str<E: de::Error>(self, v: &str) -> Result<Self::Value, E> {
        Ok(Some(self.shape.string(self.cx, self.at, v)))
    }

    fn visit_unit<E: de::Error>(self) -> Result<Self::Value, E> {
        Ok(None)
    }

    fn visit_none<E: de::Error>(self) -> Result<Self::Value, E> {
        Ok(None)
    }

    fn visit_seq<A: SeqAccess<'de>>(self, a: A) -> Result<Self::Value, A::Error> {
        self.shape.seq(self.cx, self.at, a).map(Some)
    }

    fn visit_map<A: MapAccess<'de>>(self, a: A) -> Result<Self::Value, A::Error> {
        self.shape.map(self.cx, self.at, a).map(Some)
    }
}

/// A required value: `null` is a fault.
fn required<S: Shape>(cx: &mut Faults, at: &At<'_>, v: Option<S::Out>) -> S::Out {
    v.unwrap_or_else(|| {
        cx.wrong(at, S::EXPECTED, "null");
        S::placeholder()
    })
}

/// An object's keys, each matched against the names a shape knows. An unknown key is a fault
/// at its own pointer, a repeated one a fault too; both values are skipped.
struct Keys {
    names: &'static [&'static str],
    seen: Vec<bool>,
}

impl Keys {
    fn new(names: &'static [&'static str]) -> Keys {
        Keys {
            names,
            seen: vec![false; names.len()],
        }
    }

    /// The next known key's index, with its value still to read; `None` at the object's end.
    fn next<'de, A: MapAccess<'de>>(
        &mut self,
        cx: &mut Faults,
        at: &At<'_>,
        a: &mut A,
    ) -> Result<Option<usize>, A::Error> {
        while let Some(key) = a.next_key_seed(KeySeed(self.names))? {
            match key {
                Key::Known(i) if !self.seen[i] => {
                    self.seen[i] = true;
                    return Ok(Some(i));
                }
                Key::Known(i) => {
                    cx.push(at.path().key(self.names[i]), "given more than once");
                }
                Key::Unknown(name) => {
                    let known = self.names.join(", ");
                    cx.push(
                        at.path().key(name),
                        format!("unknown field; the fields here are {known}"),
                    );
                }
            }
            a.next_value::<IgnoredAny>()?;
        }
        Ok(None)
    }

    /// Records a fault for each of `names` that was not given.
    fn require(&self, cx: &mut Faults, at: &At<'_>, names: &[&'static str]) {
        for name in names {
            let i = self.names.iter().position(|n| n == name);
            if !i.is_some_and(|i| self.seen[i]) {
                cx.push(at.path().key(*name), "required, but missing");
            }
        }
    }
}

enum Key {
    Known(usize),
    Unknown(String),
}

struct KeySeed(&'static [&'static str]);

impl<'de> DeserializeSeed<'de> for KeySeed {
    type Value = Key;

    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<Key, D::Error> {
        d.deserialize_str(self)
    }
}

impl Visitor<'_> for KeySeed {
    type Value = Key;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a field name")
    }

    fn visit_str<E: de::Error>(self, v: &str) -> Result<Key, E> {
        Ok(match self.0.iter().position(|n| *n == v) {
            Some(i) => Key::Known(i),
            None => Key::Unknown(v.to_string()),
        })
    }
}

#[derive(Clone, Copy)]
struct Number;

impl Shape for Number {
    type Out = f64;
    const EXPECTED: &'static str = "a number";

    fn placeholder() -> f64 {
        0.0
    }

    fn number(self, _: &mut Faults, _: &At<'_>, n: Num) -> f64 {
        n.as_f64()
    }
}

/// A whole number of at least 0 (the range a field allows is checked later, by its rule).
#[derive(Clone, Copy)]
struct Count;

impl Shape for Count {
    type Out = u64;
    const EXPECTED: &'static str = "a whole number of at least 0";

    fn placeholder() -> u64 {
        0
    }

    /// JSON Schema counts `6323.0` as an integer, so a float with no fraction is a count too
    /// (up to 2⁵³, where every whole float is exact).
    fn number(self, cx: &mut Faults, at: &At<'_>, n: Num) -> u64 {
        match n {
            Num::U(v) => v,
            Num::F(v) if v >= 0.0 && v.fract() == 0.0 && v <= 9_007_199_254_740_992.0 => v as u64,
            _ => {
                cx.wrong(at, Self::EXPECTED, &n.to_string());
                0
            }
        }
    }
}

#[derive(Clone, Copy)]
struct Flag;

impl Shape for Flag {
    type Out = bool;
    const EXPECTED: &'static str = "true or false";

    fn placeholder() -> bool {
        true
    }

    fn boolean(self, _: &mut Faults, _: &At<'_>, v: bool) -> bool {
        v
    }
}

#[derive(Clone, Copy)]
struct Text;

impl Shape for Text {
    type Out = String;
    const EXPECTED: &'static str = "a string";

    fn placeholder() -> String {
        String::new()
    }

    fn string(self, _: &mut Faults, _: &At<'_>, s: &str) -> String {
        s.to_string()
    }
}

/// An id: a string or an integer. A faulty one stands in as absent (a default id).
#[derive(Clone, Copy)]
struct IdShape;

impl Shape for IdShape {
    type Out = Option<Id>;
    const EXPECTED: &'static str = "an integer or a string";

    fn placeholder() -> Option<Id> {
        None
    }

    fn number(self, cx: &mut Faults, at: &At<'_>, n: Num) -> Option<Id> {
        match n {
            Num::U(v) => Some(Id::integer(v)),
            Num::I(v) => Some(Id::integer(v)),
            Num::F(_) => {
                cx.wrong(at, Self::EXPECTED, &n.to_string());
                None
            }
        }
    }

    fn string(self, _: &mut Faults, _: &At<'_>, s: &str) -> Option<Id> {
        Some(Id::text(s))
    }
}

/// A point `[x, y]`.
#[derive(Clone, Copy)]
struct Point;

impl Shape for Point {
    type Out = [f64; 2];
    const EXPECTED: &'static str = "an array of two numbers";

    fn placeholder() -> [f64; 2] {
        [0.0, 0.0]
    }

    fn seq<'de, A: SeqAccess<'de>>(
        self,
        cx: &mut Faults,
        at: &At<'_>,
        mut a: A,
    ) -> Result<[f64; 2], A::Error> {
        let mut out = [0.0; 2];
        let mut n = 0;
        loop {
            let here = At::Index(at, n);
            match a.next_element_seed(Read::new(cx, &here, Number))? {
                None => break,
                Some(v) => {
                    let v = required::<Number>(cx, &here, v);
                    if let Some(slot) = out.get_mut(n) {
                        *slot = v;
                    }
                    n += 1;
                }
            }
        }
        if n != 2 {
            let found = match n {
                1 => "1 element".to_string(),
                n => format!("{n} elements"),
            };
            cx.wrong(at, Self::EXPECTED, &found);
        }
        Ok(out)
    }
}

/// An array of values of one shape.
#[derive(Clone, Copy)]
struct List<S>(S);

impl<S: Shape + Copy> Shape for List<S> {
    type Out = Vec<S::Out>;
    const EXPECTED: &'static str = "an array";

    fn placeholder() -> Vec<S::Out> {
        Vec::new()
    }

    fn seq<'de, A: SeqAccess<'de>>(
        self,
        cx: &mut Faults,
        at: &At<'_>,
        mut a: A,
    ) -> Result<Vec<S::Out>, A::Error> {
        let mut out = Vec::with_capacity(a.size_hint().unwrap_or(0).min(4096));
        loop {
            let here = At::Index(at, out.len());
            match a.next_element_seed(Read::new(cx, &here, self.0))? {
                None => return Ok(out),
                Some(v) => out.push(required::<S>(cx, &here, v)),
            }
        }
    }
}

#[derive(Clone, Copy)]
struct AgentShape;

impl Shape for AgentShape {
    type Out = AgentDto;
    const EXPECTED: &'static str = "an object (an agent)";

    fn placeholder() -> AgentDto {
        AgentDto::default()
    }

    fn map<'de, A: MapAccess<'de>>(
        self,
        cx: &mut Faults,
        at: &At<'_>,
        mut a: A,
    ) -> Result<AgentDto, A::Error> {
        let mut out = Self::placeholder();
        let mut keys = Keys::new(&[
            "id",
            "depot",
            "start",
            "start_index",
            "end",
            "end_index",
            "speed",
            "service_factor",
            "max_tasks",
            "max_distance",
            "max_duration",
            "skills",
            "route",
            "locked",
            "available",
        ]);
        while let Some(i) = keys.next(cx, at, &mut a)? {
            let here = At::Key(at, keys.names[i]);
            match i {
                0 => out.id = a.next_value_seed(Read::new(cx, &here, IdShape))?.flatten(),
                1 => {
                    let v = a.next_value_seed(Read::new(cx, &here, Point))?;
                    out.depot = required::<Point>(cx, &here, v);
                }
                2 => out.start = a.next_value_seed(Read::new(cx, &here, Point))?,
                3 => out.start_index = a.next_value_seed(Read::new(cx, &here, Count))?,
                4 => out.end = a.next_value_seed(Read::new(cx, &here, EndShape))?.flatten(),
                5 => out.end_index = a.next_value_seed(Read::new(cx, &here, Count))?,
                6 => out.speed = a.next_value_seed(Read::new(cx, &here, Number))?,
                7 => out.service_factor = a.next_value_seed(Read::new(cx, &here, Number))?,
                8 => out.max_tasks = a.next_value_seed(Read::new(cx, &here, Count))?,
                9 => out.max_distance = a.next_value_seed(Read::new(cx, &here, Number))?,
                10 => out.max_duration = a.next_value_seed(Read::new(cx, &here, Number))?,
                11 => out.skills = a.next_value_seed(Read::new(cx, &here, List(Text)))?,
                12 => {
                    // A faulty element keeps its place (with a stand-in id that is never
                    // looked up: its pointer is at fault), so later positions stay right.
                    out.route = a
                        .next_value_seed(Read::new(cx, &here, List(IdShape)))?
                        .map(|ids| {
                            ids.into_iter()
                                .map(|id| id.unwrap_or_else(|| Id::text("")))
                                .collect()
                        })
                }
                13 => out.locked = a.next_value_seed(Read::new(cx, &here, Count))?,
                _ => out.available = a.next_value_seed(Read::new(cx, &here, Flag))?,
            }
        }
        keys.require(cx, at, &["depot"]);
        Ok(out)
    }
}

#[derive(Clone, Copy)]
struct TaskShape;

impl Shape for TaskShape {
    type Out = TaskDto;
    const EXPECTED: &'static str = "an object (a task)";

    fn placeholder() -> TaskDto {
        TaskDto::default()
    }

    fn map<'de, A: MapAccess<'de>>(
        self,
        cx: &mut Faults,
        at: &At<'_>,
        mut a: A,
    ) -> Result<TaskDto, A::Error> {
        let mut out = Self::placeholder();
        let mut keys = Keys::new(&["id", "location", "service", "skills", "agents", "agent"]);
        while let Some(i) = keys.next(cx, at, &mut a)? {
            let here = At::Key(at, keys.names[i]);
            match i {
                0 => out.id = a.next_value_seed(Read::new(cx, &here, IdShape))?.flatten(),
                1 => {
                    let v = a.next_value_seed(Read::new(cx, &here, Point))?;
                    out.location = required::<Point>(cx, &here, v);
                }
                2 => out.service = a.next_value_seed(Read::new(cx, &here, Number))?,
                3 => out.skills = a.next_value_seed(Read::new(cx, &here, List(Text)))?,
                4 => {
                    out.agents = a
                        .next_value_seed(Read::new(cx, &here, List(IdShape)))?
                        .map(|ids| ids.into_iter().flatten().collect())
                }
                _ => out.agent = a.next_value_seed(Read::new(cx, &here, IdShape))?.flatten(),
            }
        }
        keys.require(cx, at, &["location"]);
        Ok(out)
    }
}

/// Where a route ends: a point, `"open"` or `"depot"`. A faulty one stands in as absent.
#[derive(Clone, Copy)]
struct EndShape;

impl Shape for EndShape {
    type Out = Option<EndDto>;
    const EXPECTED: &'static str = r#"an array of two numbers, "open" or "depot""#;

    fn placeholder() -> Option<EndDto> {
        None
    }

    fn string(self, cx: &mut Faults, at: &At<'_>, s: &str) -> Option<EndDto> {
        match s {
            "open" => Some(EndDto::Word(EndWord::Open)),
            "depot" => Some(EndDto::Word(EndWord::Depot)),
            _ => {
                cx.wrong(at, Self::EXPECTED, &found_string(s));
                None
            }
        }
    }

    fn seq<'de, A: SeqAccess<'de>>(
        self,
        cx: &mut Faults,
        at: &At<'_>,
        a: A,
    ) -> Result<Option<EndDto>, A::Error> {
        Point.seq(cx, at, a).map(|p| Some(EndDto::Point(p)))
    }
}

struct OptionsShape;

impl Shape for OptionsShape {
    type Out = OptionsDto;
    const EXPECTED: &'static str = "an object (the options)";

    fn placeholder() -> OptionsDto {
        OptionsDto::default()
    }

    fn map<'de, A: MapAccess<'de>>(
        self,
        cx: &mut Faults,
        at: &At<'_>,
        mut a: A,
    ) -> Result<OptionsDto, A::Error> {
        let mut o = OptionsDto::default();
        let mut keys = Keys::new(&[
            "algorithm",
            "neighbors",
            "seed",
            "time_limit_s",
            "max_passes",
            "iterations",
            "unassigned",
            "mode",
        ]);
        while let Some(i) = keys.next(cx, at, &mut a)? {
            let here = At::Key(at, keys.names[i]);
            match i {
                0 => {
                    let v = a.next_value_seed(Read::new(cx, &here, Text))?;
                    o.algorithm = word(
                        cx,
                        &here,
                        v,
                        &[("paper", AlgorithmDto::Paper), ("fast", AlgorithmDto::Fast)],
                    )
                }
                1 => o.neighbors = a.next_value_seed(Read::new(cx, &here, Count))?,
                2 => o.seed = a.next_value_seed(Read::new(cx, &here, Count))?,
                3 => o.time_limit_s = a.next_value_seed(Read::new(cx, &here, Number))?,
                4 => o.max_passes = a.next_value_seed(Read::new(cx, &here, Count))?,
                5 => o.iterations = a.next_value_seed(Read::new(cx, &here, Count))?,
                6 => {
                    let v = a.next_value_seed(Read::new(cx, &here, Text))?;
                    o.unassigned = word(
                        cx,
                        &here,
                        v,
                        &[
                            ("forbid", UnassignedPolicyDto::Forbid),
                            ("allow", UnassignedPolicyDto::Allow),
                        ],
                    )
                }
                _ => {
                    let v = a.next_value_seed(Read::new(cx, &here, Text))?;
                    o.mode = word(
                        cx,
                        &here,
                        v,
                        &[("solve", ModeDto::Solve), ("evaluate", ModeDto::Evaluate)],
                    )
                }
            }
        }
        Ok(o)
    }
}

/// One of `words`, as read from a string (`None` when absent or null); another string is a
/// fault that lists them, unless the value was of the wrong kind, which is reported already.
fn word<T: Copy>(
    cx: &mut Faults,
    at: &At<'_>,
    value: Option<String>,
    words: &[(&str, T)],
) -> Option<T> {
    let s = value?;
    if let Some(&(_, w)) = words.iter().find(|(name, _)| *name == s) {
        return Some(w);
    }
    if !cx.covers(&at.path()) {
        let names: Vec<String> = words.iter().map(|(n, _)| format!("{n:?}")).collect();
        cx.wrong(at, &names.join(" or "), &found_string(&s));
    }
    None
}

/// The distance: its fields are read in any order, then checked against its `type`.
struct DistanceShape;

impl Shape for DistanceShape {
    type Out = Option<DistanceDto>;
    const EXPECTED: &'static str = "an object (the distance)";

    fn placeholder() -> Option<DistanceDto> {
        None
    }

    fn map<'de, A: MapAccess<'de>>(
        self,
        cx: &mut Faults,
        at: &At<'_>,
        mut a: A,
    ) -> Result<Option<DistanceDto>, A::Error> {
        const TYPES: &str = r#""euclidean", "geographic", "matrix" or "obstacles""#;
        let mut keys = Keys::new(&["type", "matrix", "polygons", "resolution"]);
        let (mut kind, mut matrix, mut polygons, mut resolution) = (None, None, None, None);
        while let Some(i) = keys.next(cx, at, &mut a)? {
            let here = At::Key(at, keys.names[i]);
            match i {
                0 => {
                    let v = a.next_value_seed(Read::new(cx, &here, Text))?;
                    kind = Some(required::<Text>(cx, &here, v));
                }
                1 => {
                    let v = a.next_value_seed(Read::new(cx, &here, List(List(Number))))?;
                    matrix = Some(required::<List<List<Number>>>(cx, &here, v));
                }
                2 => {
                    let v = a.next_value_seed(Read::new(cx, &here, List(List(Point))))?;
                    polygons = Some(required::<List<List<Point>>>(cx, &here, v));
                }
                _ => resolution = a.next_value_seed(Read::new(cx, &here, Number))?,
            }
        }
        keys.require(cx, at, &["type"]);
        let type_at = At::Key(at, "type");
        let Some(kind) = kind else {
            return Ok(None);
        };
        // Which of the other fields each type has.
        let (fields, dto): (&[&str], _) = match kind.as_str() {
            "euclidean" => (&[], Some(DistanceDto::Euclidean)),
            "geographic" => (&[], Some(DistanceDto::Geographic)),
            "matrix" => (
                &["matrix"],
                Some(DistanceDto::Matrix {
                    matrix: matrix.take().unwrap_or_default(),
                }),
            ),
            "obstacles" => (
                &["polygons", "resolution"],
                Some(DistanceDto::Obstacles {
                    polygons: polygons.take().unwrap_or_default(),
                    resolution: resolution.take(),
                }),
            ),
            _ if cx.covers(&type_at.path()) => return Ok(None),
            other => {
                cx.wrong(&type_at, TYPES, &found_string(other));
                return Ok(None);
            }
        };
        for (name, given) in [
            ("matrix", matrix.is_some()),
            ("polygons", polygons.is_some()),
            ("resolution", resolution.is_some()),
        ] {
            if given && !fields.contains(&name) {
                cx.push(
                    at.path().key(name),
                    format!("unknown field for a {kind:?} distance"),
                );
            }
        }
        match kind.as_str() {
            "matrix" => keys.require(cx, at, &["matrix"]),
            "obstacles" => keys.require(cx, at, &["polygons"]),
            _ => {}
        }
        Ok(dto)
    }
}

struct Root;

impl Shape for Root {
    type Out = ProblemDto;
    const EXPECTED: &'static str = "an object (a problem)";

    fn placeholder() -> ProblemDto {
        ProblemDto {
            agents: Vec::new(),
            tasks: Vec::new(),
            options: None,
            distance: None,
        }
    }

    fn map<'de, A: MapAccess<'de>>(
        self,
        cx: &mut Faults,
        at: &At<'_>,
        mut a: A,
    ) -> Result<ProblemDto, A::Error> {
        let mut p = Self::placeholder();
        let mut keys = Keys::new(&["agents", "tasks", "options", "distance"]);
        while let Some(i) = keys.next(cx, at, &mut a)? {
            let here = At::Key(at, keys.names[i]);
            match i {
                0 => {
                    let v = a.next_value_seed(Read::new(cx, &here, List(AgentShape)))?;
                    p.agents = required::<List<AgentShape>>(cx, &here, v);
                }
                1 => {
                    let v = a.next_value_seed(Read::new(cx, &here, List(TaskShape)))?;
                    p.tasks = required::<List<TaskShape>>(cx, &here, v);
                }
                2 => p.options = a.next_value_seed(Read::new(cx, &here, OptionsShape))?,
                _ => {
                    p.distance = a
                        .next_value_seed(Read::new(cx, &here, DistanceShape))?
                        .flatten()
                }
            }
        }
        keys.require(cx, at, &["agents", "tasks"]);
        Ok(p)
    }
}

/// Applies every rule beyond the body's structure and builds the problem. `faults` holds the
/// structural faults already found; a rule's verdict on a value at fault is dropped.
fn validate(dto: ProblemDto, mut faults: Faults, caps: &Caps) -> Result<Decoded, ProblemError> {
    let refuse = |faults: Faults| ProblemError { errors: faults.0 };
    // The size caps first: nothing costly is done for a body over them.
    let mut over = Faults::default();
    if dto.agents.len() > caps.max_agents {
        over.push(
            FieldPath::new().key("agents"),
            format!("at most {} agents are accepted", caps.max_agents),
        );
    }
    if dto.tasks.len() > caps.max_tasks {
        over.push(
            FieldPath::new().key("tasks"),
            format!("at most {} tasks are accepted", caps.max_tasks),
        );
    }
    // Separate starts and ends are nodes of the table too.
    let places: usize = dto
        .agents
        .iter()
        .map(|a| {
            usize::from(a.start.is_some()) + usize::from(matches!(a.end, Some(EndDto::Point(_))))
        })
        .sum();
    let nodes = dto.agents.len() + dto.tasks.len() + places;
    if matches!(dto.distance, Some(DistanceDto::Obstacles { .. }))
        && table_bytes(nodes) > caps.max_table_bytes
    {
        over.push(
            FieldPath::new().key("distance"),
            format!(
                "{nodes} nodes need a {} MiB distance table; at most {} MiB is allowed",
                table_bytes(nodes) >> 20,
                caps.max_table_bytes >> 20
            ),
        );
    }
    if !over.0.is_empty() {
        return Err(refuse(over));
    }

    let mut rules = Faults::default();
    check_magnitudes(&dto, &mut rules);
    let mode = dto
        .options
        .as_ref()
        .and_then(|o| o.mode)
        .unwrap_or_default();
    let options = options(dto.options.clone().unwrap_or_default(), &mut rules);
    let distance = match dto.distance {
        _ if faults.any_under("distance") || rules.any_under("distance") => None,
        None | Some(DistanceDto::Euclidean) => Some(Distance::Euclidean),
        Some(DistanceDto::Geographic) => Some(Distance::Geographic),
        Some(DistanceDto::Matrix { matrix }) => match Matrix::from_rows(matrix) {
            Ok(m) => Some(Distance::Matrix(Arc::new(m))),
            Err(e) => {
                e.into_iter().for_each(|f| rules.push(f.path, f.message));
                None
            }
        },
        Some(DistanceDto::Obstacles {
            polygons,
            resolution,
        }) => match Obstacles::new(polygons, resolution) {
            Ok(o) => Some(Distance::Obstacles(Arc::new(o))),
            Err(e) => {
                e.into_iter().for_each(|f| rules.push(f.path, f.message));
                None
            }
        },
    };
    let integer_ids: Vec<usize> = dto
        .agents
        .iter()
        .map(|a| &a.id)
        .chain(dto.tasks.iter().map(|t| &t.id))
        .enumerate()
        .filter(|(_, id)| id.as_ref().is_some_and(Id::is_integer))
        .map(|(node, _)| node)
        .collect();
    let agents: Vec<Agent> = name(dto.agents.iter().map(|a| a.id.as_ref()))
        .zip(&dto.agents)
        .map(|(id, a)| Agent { id, depot: a.depot })
        .collect();
    let tasks: Vec<Task> = name(dto.tasks.iter().map(|t| t.id.as_ref()))
        .zip(&dto.tasks)
        .map(|(id, t)| Task {
            id,
            location: t.location,
        })
        .collect();
    let routes = routes(&dto.agents, &tasks, &faults, &mut rules);
    // Evaluate mode sets the routes aside as the plan: the solver's rules on routes (no task
    // twice) would refuse what an evaluation reports as violations.
    let (routes, plan) = match mode {
        ModeDto::Solve => (routes, None),
        ModeDto::Evaluate => (
            vec![None; routes.len()],
            Some(routes.into_iter().map(Option::unwrap_or_default).collect()),
        ),
    };
    let fleet = fleet(
        &dto.agents,
        &dto.tasks,
        &agents,
        routes,
        &options,
        mode,
        &mut rules,
    );
    // Obstacle geometry is checked only on a body with no other fault: a stand-in point could
    // be reported as lying inside a polygon.
    let clean = faults.0.is_empty() && rules.0.is_empty();
    let (built, refused) = match distance {
        Some(d) if clean || !matches!(d, Distance::Obstacles(_)) => {
            match Problem::with_fleet(agents, tasks, d, fleet) {
                Ok(p) => {
                    // What no plan can satisfy, known only with distances: an agent whose
                    // start → end leg breaks its limits, and (unless the caller allows tasks
                    // to be left out) a task no agent can serve even alone.
                    let mut infeasible = mtsp_solver::stranded(&p);
                    if options.unassigned == UnassignedPolicy::Forbid {
                        infeasible.extend(mtsp_solver::unservable(&p));
                    }
                    if infeasible.is_empty() {
                        (Some(p), Vec::new())
                    } else {
                        (None, infeasible)
                    }
                }
                Err(e) => (None, e.errors),
            }
        }
        _ => (None, Problem::check_members(&agents, &tasks)),
    };
    for f in rules.0.into_iter().chain(refused) {
        if !faults.covers(&f.path) {
            faults.push(f.path, f.message);
        }
    }
    match built {
        Some(mut problem) if faults.0.is_empty() => {
            problem.set_integer_ids(integer_ids);
            Ok(Decoded {
                problem,
                options,
                plan,
            })
        }
        _ => Err(refuse(faults)),
    }
}

/// The solver's ids for a list: each given id's text, and for each element without one its
/// index (`"0"`, `"1"`, …), or when a given id already holds that name, the next number free.
/// The numbers tried only grow along the list, so this is linear.
fn name<'a, I>(ids: I) -> impl Iterator<Item = String> + 'a
where
    I: Iterator<Item = Option<&'a Id>> + Clone + 'a,
{
    let taken: HashSet<&str> = ids.clone().flatten().map(Id::as_str).collect();
    let mut next = 0usize;
    ids.enumerate().map(move |(i, id)| match id {
        Some(id) => id.as_str().to_string(),
        None => {
            next = next.max(i);
            while taken.contains(next.to_string().as_str()) {
                next += 1;
            }
            next += 1;
            (next - 1).to_string()
        }
    })
}

/// Each agent's `route` as task indices, each element in its place: an id that is no task's
/// is a fault at its pointer, and it and an element already at fault stand in as `usize::MAX`
/// (no task), which the solver's own check then reports at the same, covered, pointer.
fn routes(
    agent_dtos: &[AgentDto],
    tasks: &[Task],
    structural: &Faults,
    out: &mut Faults,
) -> Vec<Option<Vec<usize>>> {
    let ids: std::collections::HashMap<&str, usize> = tasks
        .iter()
        .enumerate()
        .map(|(i, t)| (t.id.as_str(), i))
        .collect();
    agent_dtos
        .iter()
        .enumerate()
        .map(|(g, a)| {
            let route = a.route.as_ref()?;
            let at = |p: usize| {
                FieldPath::new()
                    .key("agents")
                    .index(g)
                    .key("route")
                    .index(p)
            };
            Some(
                route
                    .iter()
                    .enumerate()
                    .map(|(p, id)| match ids.get(id.as_str()) {
                        _ if structural.covers(&at(p)) => usize::MAX,
                        Some(&t) => t,
                        None => {
                            out.push(at(p), format!("no task has the id {:?}", id.as_str()));
                            usize::MAX
                        }
                    })
                    .collect(),
            )
        })
        .collect()
}

/// The fleet fields, if any agent or task has one, with the rules a field decides alone: a
/// point or its row but not both, indices that fit, agents named that exist, and `paper`
/// refusing all but a warm start (its Algorithm 1 has none of them; the main pipeline, which
/// it shares with `fast`, starts from routes). `routes` are the agents' routes as indices
/// (`None` where an agent has none, and everywhere in evaluate mode, whose plan is set aside);
/// in evaluate mode `locked` is ignored too: it binds a search, and none runs.
fn fleet(
    agent_dtos: &[AgentDto],
    task_dtos: &[TaskDto],
    agents: &[Agent],
    routes: Vec<Option<Vec<usize>>>,
    options: &Options,
    mode: ModeDto,
    out: &mut Faults,
) -> Option<Fleet> {
    let evaluate = mode == ModeDto::Evaluate;
    let first_agent = agent_dtos.iter().position(|a| match mode {
        ModeDto::Solve => a.has_fleet_fields(),
        ModeDto::Evaluate => a.describes_fleet(),
    });
    let first_task = task_dtos.iter().position(TaskDto::has_fleet_fields);
    if first_agent.is_none() && first_task.is_none() {
        return None;
    }
    let searched_agent = agent_dtos
        .iter()
        .position(|a| a.describes_fleet() || a.locked.is_some());
    if options.algorithm == Algorithm::Paper && !evaluate {
        let field = match (searched_agent, first_task) {
            (Some(g), _) => Some(format!("agents[{g}]'s fleet fields")),
            (None, Some(i)) => Some(format!("tasks[{i}]'s fleet fields")),
            (None, None) => None,
        };
        if let Some(field) = field {
            out.push(
                FieldPath::new().key("options").key("algorithm"),
                format!(
                    "\"paper\" is Algorithm 1 as published and cannot honour {field} (start, \
                     end, speed, service, limits, skills, agents, locked, available, agent); \
                     use \"fast\""
                ),
            );
        }
    }
    let index = |v: u64| usize::try_from(v).unwrap_or(usize::MAX);
    let mut specs = Vec::with_capacity(agent_dtos.len());
    for (g, a) in agent_dtos.iter().enumerate() {
        let at = |key: &'static str| FieldPath::new().key("agents").index(g).key(key);
        let start = match (a.start, a.start_index) {
            (Some(_), Some(_)) => {
                out.push(at("start_index"), "give start or start_index, not both");
                None
            }
            (Some(p), None) => Some(Place::Point(p)),
            (None, Some(r)) => Some(Place::Row(index(r))),
            (None, None) => None,
        };
        let end = match (&a.end, a.end_index) {
            (Some(_), Some(_)) => {
                out.push(at("end_index"), "give end or end_index, not both");
                End::Depot
            }
            (Some(EndDto::Point(p)), None) => End::At(Place::Point(*p)),
            (Some(EndDto::Word(EndWord::Open)), None) => End::Open,
            (Some(EndDto::Word(EndWord::Depot)), None) | (None, None) => End::Depot,
            (None, Some(r)) => End::At(Place::Row(index(r))),
        };
        for (p, key) in [
            (a.start, "start"),
            (
                a.end.as_ref().and_then(|e| match e {
                    EndDto::Point(p) => Some(*p),
                    EndDto::Word(_) => None,
                }),
                "end",
            ),
        ] {
            if p.is_some_and(|p| p.iter().any(|v| v.abs() > MAX_COORDINATE)) {
                out.push(
                    at(key),
                    format!("values must lie within ±{MAX_COORDINATE:e}"),
                );
            }
        }
        specs.push(AgentSpec {
            start,
            end,
            speed: a.speed.unwrap_or(1.0),
            service_factor: a.service_factor.unwrap_or(1.0),
            max_tasks: a.max_tasks.map(index),
            max_distance: a.max_distance,
            max_duration: a.max_duration,
            skills: a.skills.clone().unwrap_or_default(),
            route: routes.get(g).cloned().flatten(),
            locked: match mode {
                ModeDto::Solve => a.locked.map_or(0, index),
                ModeDto::Evaluate => 0,
            },
            available: a.available.unwrap_or(true),
        });
    }
    let ids: std::collections::HashMap<&str, usize> = agents
        .iter()
        .enumerate()
        .map(|(g, a)| (a.id.as_str(), g))
        .collect();
    let mut tasks = Vec::with_capacity(task_dtos.len());
    for (i, t) in task_dtos.iter().enumerate() {
        let agents = t.agents.as_ref().map(|list| {
            list.iter()
                .enumerate()
                .filter_map(|(j, id)| match ids.get(id.as_str()) {
                    Some(&g) => Some(g),
                    None => {
                        out.push(
                            FieldPath::new()
                                .key("tasks")
                                .index(i)
                                .key("agents")
                                .index(j),
                            format!("no agent has the id {:?}", id.as_str()),
                        );
                        None
                    }
                })
                .collect()
        });
        let agent = t.agent.as_ref().and_then(|id| match ids.get(id.as_str()) {
            Some(&g) => Some(g),
            None => {
                out.push(
                    FieldPath::new().key("tasks").index(i).key("agent"),
                    format!("no agent has the id {:?}", id.as_str()),
                );
                None
            }
        });
        tasks.push(TaskSpec {
            service: t.service.unwrap_or(0.0),
            skills: t.skills.clone().unwrap_or_default(),
            agents,
            agent,
        });
    }
    Some(Fleet {
        agents: specs,
        tasks,
    })
}

/// Refuses coordinates and distances beyond ±`MAX_COORDINATE`, one fault per point or row.
fn check_magnitudes(dto: &ProblemDto, out: &mut Faults) {
    let mut check = |path: FieldPath, values: &[f64]| {
        if values.iter().any(|v| v.abs() > MAX_COORDINATE) {
            out.push(path, format!("values must lie within ±{MAX_COORDINATE:e}"));
        }
    };
    for (i, a) in dto.agents.iter().enumerate() {
        check(
            FieldPath::new().key("agents").index(i).key("depot"),
            &a.depot,
        );
    }
    for (i, t) in dto.tasks.iter().enumerate() {
        check(
            FieldPath::new().key("tasks").index(i).key("location"),
            &t.location,
        );
    }
    let distance = FieldPath::new().key("distance");
    match &dto.distance {
        Some(DistanceDto::Matrix { matrix }) => {
            for (i, row) in matrix.iter().enumerate() {
                check(distance.clone().key("matrix").index(i), row);
            }
        }
        Some(DistanceDto::Obstacles { polygons, .. }) => {
            for (j, poly) in polygons.iter().enumerate() {
                for (i, v) in poly.iter().enumerate() {
                    check(distance.clone().key("polygons").index(j).index(i), v);
                }
            }
        }
        _ => {}
    }
}

/// The options' ranges; a value out of range is reported and the default used.
fn options(dto: OptionsDto, out: &mut Faults) -> Options {
    let mut o = Options::default();
    let at = |k| FieldPath::new().key("options").key(k);
    if let Some(a) = dto.algorithm {
        o.algorithm = match a {
            AlgorithmDto::Paper => Algorithm::Paper,
            AlgorithmDto::Fast => Algorithm::Fast,
        };
    }
    if let Some(m) = dto.neighbors {
        if (1..=MAX_NEIGHBORS).contains(&m) {
            o.neighbors = m as usize;
        } else {
            out.push(
                at("neighbors"),
                format!("must be between 1 and {MAX_NEIGHBORS}, not {m}"),
            );
        }
    }
    if let Some(s) = dto.seed {
        o.seed = s;
    }
    if let Some(t) = dto.time_limit_s {
        if t.is_finite() && t > 0.0 && t <= MAX_TIME_LIMIT_S {
            o.time_limit = Some(Duration::from_secs_f64(t));
        } else {
            out.push(
                at("time_limit_s"),
                format!("must be more than 0 and at most {MAX_TIME_LIMIT_S} seconds, not {t}"),
            );
        }
    }
    if let Some(p) = dto.max_passes {
        match u32::try_from(p) {
            Ok(p) => o.max_passes = Some(p),
            Err(_) => out.push(
                at("max_passes"),
                format!("must be at most {}, not {p}", u32::MAX),
            ),
        }
    }
    if let Some(u) = dto.unassigned {
        o.unassigned = u.into();
    }
    if let Some(i) = dto.iterations {
        if (1..=MAX_ITERATIONS).contains(&i) {
            o.iterations = Some(i);
        } else {
            out.push(
                at("iterations"),
                format!("must be between 1 and {MAX_ITERATIONS}, not {i}"),
            );
        }
    }
    o
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(s: &str) -> Result<Decoded, DecodeError> {
        decode(s.as_bytes(), &Caps::default())
    }

    fn faults(s: &str) -> Vec<(String, String)> {
        match run(s) {
            Err(DecodeError::Invalid(p)) => p
                .errors
                .iter()
                .map(|f| (f.path.pointer(), f.message.clone()))
                .collect(),
            Err(DecodeError::Syntax(e)) => panic!("syntax error {e}"),
            Ok(_) => panic!("{s} decoded"),
        }
    }

    fn pointers(s: &str) -> Vec<String> {
        faults(s).into_iter().map(|(p, _)| p).collect()
    }

    #[test]
    fn the_documented_example_decodes() {
        let d = run(
            r#"{"agents": [{"id": "uav-1", "depot": [0.1, 0.2]}], "tasks": [{"id": "t-1", "location": [0.5, 0.5]}],
               "options": {"algorithm": "fast", "neighbors": 5, "seed": 1, "time_limit_s": 30}}"#,
        )
        .unwrap();
        assert_eq!(d.problem.agents()[0].id, "uav-1");
        assert_eq!(d.options.time_limit, Some(Duration::from_secs(30)));
        assert_eq!(d.options.algorithm, Algorithm::Fast);
        assert_eq!(d.options.neighbors, 5);
    }

    #[test]
    fn null_optional_fields_are_absent() {
        let d = run(r#"{"agents": [{"id": null, "depot": [0, 0]}], "tasks": [{"location": [1, 1]}], "options": {"seed": null}, "distance": null}"#).unwrap();
        assert_eq!(d.problem.agents()[0].id, "0");
        assert_eq!(*d.problem.distance(), Distance::Euclidean);
    }

    #[test]
    fn ids_default_to_the_index() {
        let d = run(r#"{"agents": [{"depot": [0, 0]}], "tasks": [{"location": [1, 1]}, {"location": [2, 2]}]}"#).unwrap();
        assert_eq!(d.problem.tasks()[1].id, "1");
    }

    #[test]
    fn default_ids_skip_the_ids_given() {
        let d = run(r#"{"agents": [{"depot": [0, 0]}], "tasks": [{"id": "1", "location": [1, 1]}, {"location": [2, 2]}, {"id": 2, "location": [3, 3]}, {"location": [4, 4]}, {"location": [5, 5]}]}"#).unwrap();
        let ids: Vec<&str> = d.problem.tasks().iter().map(|t| t.id.as_str()).collect();
        assert_eq!(ids, ["1", "3", "2", "4", "5"]);
        let d = run(r#"{"agents": [{"depot": [0, 0]}], "tasks": [{"location": [1, 1]}, {"id": "0", "location": [2, 2]}, {"location": [3, 3]}]}"#).unwrap();
        let ids: Vec<&str> = d.problem.tasks().iter().map(|t| t.id.as_str()).collect();
        assert_eq!(ids, ["1", "0", "2"]);
    }

    #[test]
    fn integer_ids_are_accepted_and_remembered() {
        let d = run(r#"{"agents": [{"id": 7, "depot": [0, 0]}, {"id": "7b", "depot": [0, 0]}], "tasks": [{"id": -2, "location": [1, 1]}, {"id": "3", "location": [2, 2]}]}"#).unwrap();
        let p = &d.problem;
        assert_eq!(p.agents()[0].id, "7");
        assert_eq!(Id::of_agent(p, 0), Id::integer(7));
        assert_eq!(Id::of_agent(p, 1), Id::text("7b"));
        assert_eq!(Id::of_task(p, 0), Id::integer(-2));
        assert_eq!(Id::of_task(p, 1), Id::text("3"));
    }

    #[test]
    fn an_integer_and_a_string_with_the_same_digits_collide() {
        let f = faults(
            r#"{"agents": [{"depot": [0, 0]}], "tasks": [{"id": 1, "location": [1, 1]}, {"id": "1", "location": [2, 2]}]}"#,
        );
        assert_eq!(f.len(), 1, "{f:?}");
        assert_eq!(f[0].0, "/tasks/1/id");
        assert!(f[0].1.contains("duplicate"), "{f:?}");
    }

    #[test]
    fn ids_of_other_kinds_are_refused() {
        let f = faults(
            r#"{"agents": [{"id": 1.5, "depot": [0, 0]}], "tasks": [{"id": true, "location": [1, 1]}]}"#,
        );
        assert_eq!(
            f,
            [
                (
                    "/agents/0/id".into(),
                    "expected an integer or a string, found 1.5".into()
                ),
                (
                    "/tasks/0/id".into(),
                    "expected an integer or a string, found true".into()
                ),
            ]
        );
    }

    #[test]
    fn type_errors_carry_their_pointer() {
        assert_eq!(
            pointers(
                r#"{"agents": [{"depot": [0, 0]}], "tasks": [{"location": [1, 1]}, {"location": [2]}]}"#
            ),
            ["/tasks/1/location"]
        );
        assert_eq!(
            pointers(r#"{"agents": [{"depot": "x"}], "tasks": [{"location": [1, 1]}]}"#),
            ["/agents/0/depot"]
        );
        assert_eq!(
            pointers(r#"{"agents": [{"depot": [0, "y"]}], "tasks": [{"location": [1, 1]}]}"#),
            ["/agents/0/depot/1"]
        );
    }

    #[test]
    fn messages_say_what_was_expected_and_found_without_rust_types() {
        let f = faults(
            r#"{"agents": [{"depot": "x"}], "tasks": [{"location": [1, 1]}], "options": {"seed": -1, "neighbors": 2.5}}"#,
        );
        let messages: Vec<&str> = f.iter().map(|(_, m)| m.as_str()).collect();
        assert_eq!(
            messages,
            [
                r#"expected an array of two numbers, found the string "x""#,
                "expected a whole number of at least 0, found -1",
                "expected a whole number of at least 0, found 2.5",
            ]
        );
        for m in messages {
            for rust in ["f64", "u64", "u32", "usize", "struct", "variant"] {
                assert!(!m.contains(rust), "{m}");
            }
        }
    }

    #[test]
    fn every_fault_is_reported_at_its_pointer() {
        let f = pointers(
            r#"{"agents": [{"id": "a", "depot": [0, 0]}, {"id": "a", "depot": "here"}],
                "tasks": [{"location": [1, 1], "colour": "red"}],
                "options": {"neighbors": 0, "speeed": 2}}"#,
        );
        assert_eq!(
            f,
            [
                "/agents/1/depot",
                "/tasks/0/colour",
                "/options/speeed",
                "/options/neighbors",
                "/agents/1/id"
            ]
        );
    }

    #[test]
    fn the_number_of_faults_is_capped() {
        let tasks: Vec<String> = (0..500)
            .map(|_| r#"{"location": "x"}"#.to_string())
            .collect();
        let body = format!(
            r#"{{"agents": [{{"depot": [0, 0]}}], "tasks": [{}]}}"#,
            tasks.join(",")
        );
        let f = faults(&body);
        assert_eq!(f.len(), MAX_ERRORS);
        assert_eq!(f[99].0, "/tasks/99/location");
    }

    #[test]
    fn unknown_fields_are_named_at_their_own_pointer() {
        assert_eq!(
            pointers(
                r#"{"agents": [{"depot": [0, 0]}], "tasks": [{"location": [1, 1]}], "colour": "red"}"#
            ),
            ["/colour"]
        );
        assert_eq!(
            pointers(
                r#"{"agents": [{"depot": [0, 0]}], "tasks": [{"location": [1, 1]}], "distance": {"type": "euclidean", "x": 1}}"#
            ),
            ["/distance/x"]
        );
        assert_eq!(
            pointers(
                r#"{"agents": [{"depot": [0, 0]}], "tasks": [{"location": [1, 1]}], "distance": {"type": "euclidean", "matrix": [[0]]}}"#
            ),
            ["/distance/matrix"]
        );
        // A key holding `/` or `~` is escaped as RFC 6901 says.
        assert_eq!(
            pointers(
                r#"{"agents": [{"depot": [0, 0]}], "tasks": [{"location": [1, 1]}], "a/b~c": 1}"#
            ),
            ["/a~1b~0c"]
        );
    }

    #[test]
    fn iterations_errors_name_their_field() {
        assert_eq!(
            pointers(
                r#"{"agents": [{"depot": [0, 0]}], "tasks": [{"location": [1, 1]}], "options": {"iterations": 0}}"#
            ),
            ["/options/iterations"]
        );
        assert_eq!(
            pointers(
                r#"{"agents": [{"depot": [0, 0]}], "tasks": [{"location": [1, 1]}], "options": {"iterations": "many"}}"#
            ),
            ["/options/iterations"]
        );
    }

    #[test]
    fn a_whole_float_is_a_count_as_json_schema_says() {
        let d = run(
            r#"{"agents": [{"depot": [0, 0]}], "tasks": [{"location": [1, 1]}], "options": {"max_passes": 6323.0, "iterations": 2.0}}"#,
        )
        .unwrap_or_else(|_| panic!("a whole float is an integer"));
        assert_eq!(d.options.max_passes, Some(6323));
        assert_eq!(d.options.iterations, Some(2));
        assert_eq!(
            pointers(
                r#"{"agents": [{"depot": [0, 0]}], "tasks": [{"location": [1, 1]}], "options": {"max_passes": 2.5}}"#
            ),
            ["/options/max_passes"]
        );
    }

    #[test]
    fn a_time_limit_past_the_ceiling_says_the_ceiling() {
        let f = faults(
            r#"{"agents": [{"depot": [0, 0]}], "tasks": [{"location": [1, 1]}], "options": {"time_limit_s": 1e12}}"#,
        );
        assert_eq!(f.len(), 1);
        assert_eq!(f[0].0, "/options/time_limit_s");
        assert!(f[0].1.contains("at most 1000000000 seconds"), "{f:?}");
    }

    #[test]
    fn arrays_are_refused_where_objects_belong() {
        assert_eq!(
            faults(r#"[[{"depot":[0,0]}],[{"location":[3,4]}]]"#),
            [(
                "".to_string(),
                "expected an object (a problem), found an array".to_string()
            )]
        );
        assert_eq!(
            pointers(
                r#"{"agents": [{"depot": [0, 0]}], "tasks": [{"location": [1, 1]}], "options": [null, null]}"#
            ),
            ["/options"]
        );
        assert_eq!(
            pointers(r#"{"agents": [[null, [0, 0]]], "tasks": [{"location": [1, 1]}]}"#),
            ["/agents/0"]
        );
        assert_eq!(pointers("null"), [""]);
    }

    #[test]
    fn missing_and_repeated_fields_are_named() {
        assert_eq!(pointers(r#"{"agents": [{"depot": [0, 0]}]}"#), ["/tasks"]);
        assert_eq!(
            pointers(r#"{"agents": [{"id": "x"}], "tasks": [{"location": [1, 1]}]}"#),
            ["/agents/0/depot"]
        );
        assert_eq!(
            pointers(
                r#"{"agents": [{"depot": [0, 0]}], "tasks": [{"location": [1, 1]}], "tasks": []}"#
            ),
            ["/tasks"]
        );
        assert_eq!(
            pointers(
                r#"{"agents": [{"depot": [0, 0]}], "tasks": [{"location": [1, 1]}], "distance": {"type": "matrix"}}"#
            ),
            ["/distance/matrix"]
        );
        assert_eq!(
            pointers(
                r#"{"agents": [{"depot": [0, 0]}], "tasks": [{"location": [1, 1]}], "distance": {"type": "manhattan"}}"#
            ),
            ["/distance/type"]
        );
    }

    #[test]
    fn semantic_errors_are_all_reported() {
        let p = pointers(
            r#"{"agents": [{"id": "a", "depot": [0, 0]}, {"id": "a", "depot": [0, 0]}], "tasks": [{"location": [1, 1]}],
                          "options": {"neighbors": 0, "time_limit_s": -1}}"#,
        );
        assert_eq!(
            p,
            [
                "/options/neighbors",
                "/options/time_limit_s",
                "/agents/1/id"
            ]
        );
    }

    #[test]
    fn matrix_size_is_checked_against_the_nodes() {
        assert_eq!(
            pointers(
                r#"{"agents": [{"depot": [0, 0]}], "tasks": [{"location": [1, 1]}], "distance": {"type": "matrix", "matrix": [[0]]}}"#
            ),
            ["/distance/matrix"]
        );
    }

    #[test]
    fn a_fault_elsewhere_does_not_hide_member_faults() {
        // The distance is unusable, yet the duplicate id is still reported.
        assert_eq!(
            pointers(
                r#"{"agents": [{"depot": [0, 0]}], "tasks": [{"id": "a", "location": [1, 1]}, {"id": "a", "location": [2, 2]}], "distance": {"type": "matrix", "matrix": "x"}}"#
            ),
            ["/distance/matrix", "/tasks/1/id"]
        );
    }

    #[test]
    fn coordinates_are_capped() {
        assert_eq!(
            pointers(
                r#"{"agents": [{"depot": [0, 0]}], "tasks": [{"location": [1e13, 1]}], "distance": {"type": "matrix", "matrix": [[0, 1], [-2e12, 0]]}}"#
            ),
            ["/tasks/0/location", "/distance/matrix/1"]
        );
    }

    #[test]
    fn size_caps_point_at_the_list() {
        let caps = Caps {
            max_agents: 1,
            ..Caps::default()
        };
        let body = br#"{"agents": [{"depot": [0, 0]}, {"depot": [1, 1]}], "tasks": [{"location": [1, 1]}]}"#;
        match decode(body, &caps) {
            Err(DecodeError::Invalid(e)) => assert_eq!(e.errors[0].path.pointer(), "/agents"),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn geographic_problems_decode_and_out_of_range_points_are_named() {
        let d = run(r#"{"agents": [{"depot": [2.35, 48.85]}], "tasks": [{"location": [-0.12, 51.5]}], "distance": {"type": "geographic"}}"#).unwrap();
        assert_eq!(*d.problem.distance(), Distance::Geographic);
        assert_eq!(
            pointers(
                r#"{"agents": [{"depot": [2.35, 48.85]}], "tasks": [{"location": [1, 1]}, {"location": [181, 0]}], "distance": {"type": "geographic"}}"#
            ),
            ["/tasks/1/location"]
        );
    }

    #[test]
    fn distance_fields_come_in_any_order() {
        let d = run(r#"{"distance": {"matrix": [[0, 1], [1, 0]], "type": "matrix"}, "tasks": [{"location": [1, 1]}], "agents": [{"depot": [0, 0]}]}"#).unwrap();
        assert!(matches!(d.problem.distance(), Distance::Matrix(_)));
    }

    #[test]
    fn malformed_json_is_a_syntax_error() {
        for body in ["{\"agents\": [", r#"{"agents": [], "tasks": []} x"#, ""] {
            assert!(matches!(run(body), Err(DecodeError::Syntax(_))), "{body}");
        }
    }

    #[test]
    fn fleet_fields_decode_into_the_fleet() {
        let d = run(r#"{"agents": [
            {"id": "uav-1", "depot": [0, 0], "start": [4, 1], "speed": 15, "service_factor": 0.5,
             "max_tasks": 3, "max_distance": 1000, "max_duration": 500, "skills": ["camera"]},
            {"id": "uav-2", "depot": [10, 10], "end": "open"},
            {"id": "ugv-1", "depot": [10, 0], "end": [0, 10]}],
          "tasks": [{"id": "t-1", "location": [1, 2], "service": 90, "skills": ["camera"], "agents": ["uav-1", "ugv-1"]},
                    {"id": "t-2", "location": [8, 8]}],
          "options": {"unassigned": "allow"}}"#)
        .unwrap();
        let f = d.problem.fleet().expect("fleet fields");
        assert_eq!(f.agents[0].start, Some(Place::Point([4.0, 1.0])));
        assert_eq!(f.agents[0].speed, 15.0);
        assert_eq!(f.agents[0].max_tasks, Some(3));
        assert_eq!(f.agents[1].end, End::Open);
        assert_eq!(f.agents[2].end, End::At(Place::Point([0.0, 10.0])));
        assert_eq!(f.tasks[0].agents, Some(vec![0, 2]));
        assert_eq!(f.tasks[1].service, 0.0);
        assert_eq!(d.options.unassigned, UnassignedPolicy::Allow);
    }

    #[test]
    fn without_fleet_fields_there_is_no_fleet() {
        let d = run(r#"{"agents": [{"depot": [0, 0]}], "tasks": [{"location": [1, 1]}], "options": {"unassigned": "allow"}}"#).unwrap();
        assert!(d.problem.fleet().is_none());
    }

    #[test]
    fn matrix_problems_take_extra_rows_by_index() {
        // One agent, one task, then two extra rows: its start (2) and end (3).
        let body = r#"{"agents": [{"depot": [0, 0], "start_index": 2, "end_index": 3}], "tasks": [{"location": [1, 1]}],
            "distance": {"type": "matrix", "matrix": [[0,1,1,1],[1,0,2,3],[1,2,0,1],[1,3,1,0]]}}"#;
        let d = run(body).unwrap();
        assert_eq!(
            d.problem.fleet().unwrap().agents[0].start,
            Some(Place::Row(2))
        );
        let bad = r#"{"agents": [{"depot": [0, 0], "start_index": 7, "start": [1, 1]}], "tasks": [{"location": [1, 1]}],
            "distance": {"type": "matrix", "matrix": [[0,1,1],[1,0,2],[1,2,0]]}}"#;
        assert_eq!(pointers(bad)[0], "/agents/0/start_index");
        let bad = r#"{"agents": [{"depot": [0, 0], "start_index": 7}], "tasks": [{"location": [1, 1]}],
            "distance": {"type": "matrix", "matrix": [[0,1,1],[1,0,2],[1,2,0]]}}"#;
        assert_eq!(pointers(bad), ["/agents/0/start_index"]);
        // Extra rows without any start or end to use them stay a size fault.
        let bad = r#"{"agents": [{"depot": [0, 0], "speed": 2}], "tasks": [{"location": [1, 1]}],
            "distance": {"type": "matrix", "matrix": [[0,1,1],[1,0,2],[1,2,0]]}}"#;
        assert_eq!(pointers(bad), ["/distance/matrix"]);
    }

    #[test]
    fn bad_fleet_fields_are_named_by_pointer() {
        let faults = faults(
            r#"{"agents": [
            {"id": "a", "depot": [0, 0], "speed": -1, "service_factor": -2, "max_distance": -3, "end": "home", "start": [1]},
            {"id": "b", "depot": [0, 0], "speed": 0}],
          "tasks": [{"location": [1, 1], "service": -1, "agents": ["a", "zz"], "skills": "x"}],
          "options": {"unassigned": "sometimes"}}"#,
        );
        let pointers: Vec<&str> = faults.iter().map(|(p, _)| p.as_str()).collect();
        for p in [
            "/agents/0/speed",
            "/agents/0/service_factor",
            "/agents/0/max_distance",
            "/agents/0/end",
            "/agents/0/start",
            "/agents/1/speed",
            "/tasks/0/service",
            "/tasks/0/agents/1",
            "/tasks/0/skills",
            "/options/unassigned",
        ] {
            assert!(pointers.contains(&p), "{p} missing from {faults:?}");
        }
    }

    #[test]
    fn a_point_inside_an_obstacle_or_off_the_globe_is_named() {
        let body = r#"{"agents": [{"depot": [0, 0], "start": [5, 5]}], "tasks": [{"location": [1, 1]}],
            "distance": {"type": "obstacles", "polygons": [[[4,4],[6,4],[6,6],[4,6]]]}}"#;
        assert_eq!(pointers(body), ["/agents/0/start"]);
        let body = r#"{"agents": [{"depot": [0, 0], "end": [0, 95]}], "tasks": [{"location": [1, 1]}],
            "distance": {"type": "geographic"}}"#;
        assert_eq!(pointers(body), ["/agents/0/end"]);
    }

    #[test]
    fn forbid_refuses_a_task_no_agent_can_serve_and_allow_accepts_it() {
        let body = |policy: &str| {
            format!(
                r#"{{"agents": [{{"depot": [0, 0], "skills": ["camera"], "max_distance": 10}}],
                "tasks": [{{"location": [1, 0]}}, {{"location": [2, 0], "skills": ["thermal"]}}, {{"location": [50, 0]}}],
                "options": {{"unassigned": "{policy}"}}}}"#
            )
        };
        let f = faults(&body("forbid"));
        assert_eq!(f[0].0, "/tasks/1/skills", "{f:?}");
        assert!(f[0].1.contains("skills"), "{f:?}");
        assert_eq!(f[1].0, "/tasks/2", "{f:?}");
        assert!(f[1].1.contains("max_distance"), "{f:?}");
        assert!(run(&body("allow")).is_ok());
        // The default is forbid.
        assert!(run(&body("forbid").replace(r#""unassigned": "forbid""#, r#""seed": 1"#)).is_err());
    }

    #[test]
    fn an_agent_whose_own_landing_breaks_its_range_is_refused() {
        let body = r#"{"agents": [{"depot": [0, 0], "start": [0, 100], "max_distance": 10}], "tasks": [{"location": [1, 0]}],
            "options": {"unassigned": "allow"}}"#;
        assert_eq!(pointers(body), ["/agents/0/max_distance"]);
    }

    #[test]
    fn paper_refuses_fleet_fields_at_the_algorithm() {
        let f = faults(
            r#"{"agents": [{"depot": [0, 0], "speed": 2}], "tasks": [{"location": [1, 1]}], "options": {"algorithm": "paper"}}"#,
        );
        assert_eq!(f.len(), 1);
        assert_eq!(f[0].0, "/options/algorithm");
        assert!(f[0].1.contains("agents[0]"), "{f:?}");
    }

    const TWO_BY_THREE: &str = r#""agents": [{"id": "a", "depot": [0, 0]}, {"id": 7, "depot": [10, 0]}],
        "tasks": [{"id": "t", "location": [1, 1]}, {"id": 2, "location": [9, 1]}, {"id": "u", "location": [5, 5]}]"#;

    fn with(agents: &str, tasks: &str, options: &str) -> String {
        format!(r#"{{"agents": {agents}, "tasks": {tasks}, "options": {options}}}"#)
    }

    #[test]
    fn routes_and_pins_map_ids_to_indices() {
        let d = run(&format!(r#"{{{TWO_BY_THREE}}}"#)
            .replace(
                r#""depot": [10, 0]}"#,
                r#""depot": [10, 0], "route": [2, "u"], "locked": 1}"#,
            )
            .replace(
                r#""location": [1, 1]}"#,
                r#""location": [1, 1], "agent": "a"}"#,
            ))
        .unwrap();
        let f = d.problem.fleet().expect("fleet fields");
        assert_eq!(f.agents[1].route, Some(vec![1, 2]));
        assert_eq!(f.agents[1].locked, 1);
        assert_eq!(f.agents[0].route, None);
        assert_eq!(f.tasks[0].agent, Some(0));
        assert!(d.plan.is_none());
    }

    #[test]
    fn a_routes_only_problem_is_a_warm_start_that_paper_takes() {
        let body = with(
            r#"[{"depot": [0, 0], "route": ["1", "0"]}]"#,
            r#"[{"location": [1, 1]}, {"location": [2, 2]}]"#,
            r#"{"algorithm": "paper"}"#,
        );
        let d = run(&body).unwrap();
        let f = d.problem.fleet().unwrap();
        assert!(f.is_plain());
        assert_eq!(f.warm_routes(), [vec![1, 0]]);
        for field in [r#""locked": 0"#, r#""available": true"#] {
            let body = body.replace(
                r#""depot": [0, 0]"#,
                &format!(r#""depot": [0, 0], {field}"#),
            );
            assert_eq!(pointers(&body), ["/options/algorithm"], "{field}");
        }
        let pinned = body.replace(
            r#""location": [1, 1]"#,
            r#""location": [1, 1], "agent": "0""#,
        );
        assert_eq!(pointers(&pinned), ["/options/algorithm"]);
    }

    #[test]
    fn unknown_ids_in_routes_and_pins_are_named_at_their_pointer() {
        let f = faults(&with(
            r#"[{"id": "a", "depot": [0, 0], "route": ["t", "u", "zz", "t"]}]"#,
            r#"[{"id": "t", "location": [1, 1]}, {"id": "u", "location": [2, 2], "agent": "b"}]"#,
            "{}",
        ));
        let p: Vec<&str> = f.iter().map(|(p, _)| p.as_str()).collect();
        // The unknown id keeps its place: the repeat after it is at /3, not /2.
        assert_eq!(
            p,
            ["/agents/0/route/2", "/tasks/1/agent", "/agents/0/route/3"],
            "{f:?}"
        );
        assert!(f[0].1.contains("\"zz\""), "{f:?}");
        assert!(f[1].1.contains("\"b\""), "{f:?}");
    }

    #[test]
    fn the_solvers_plan_rules_reach_the_answer_at_their_pointers() {
        let cases = [
            (
                r#"[{"depot": [0, 0], "route": ["0", "0"]}, {"depot": [1, 1]}]"#,
                r#"[{"location": [1, 1]}, {"location": [2, 2]}]"#,
                "/agents/0/route/1",
            ),
            (
                r#"[{"depot": [0, 0], "route": ["0"]}, {"depot": [1, 1], "route": ["1", "0"]}]"#,
                r#"[{"location": [1, 1]}, {"location": [2, 2]}]"#,
                "/agents/1/route/1",
            ),
            (
                r#"[{"depot": [0, 0], "route": ["0"], "locked": 2}, {"depot": [1, 1]}]"#,
                r#"[{"location": [1, 1]}, {"location": [2, 2]}]"#,
                "/agents/0/locked",
            ),
            (
                r#"[{"depot": [0, 0]}, {"depot": [1, 1], "available": false}]"#,
                r#"[{"location": [1, 1]}, {"location": [2, 2], "agent": "1"}]"#,
                "/tasks/1/agent",
            ),
            (
                r#"[{"depot": [0, 0], "available": "no"}]"#,
                r#"[{"location": [1, 1]}]"#,
                "/agents/0/available",
            ),
            (
                r#"[{"depot": [0, 0], "locked": -1}]"#,
                r#"[{"location": [1, 1]}]"#,
                "/agents/0/locked",
            ),
        ];
        for (agents, tasks, pointer) in cases {
            assert_eq!(pointers(&with(agents, tasks, "{}")), [pointer], "{agents}");
        }
    }

    #[test]
    fn evaluate_mode_sets_the_routes_aside_as_the_plan() {
        let agents = r#"[{"depot": [0, 0], "route": ["0", "0"], "locked": 5}, {"depot": [1, 1], "route": ["0"]}]"#;
        let tasks = r#"[{"location": [1, 1]}, {"location": [2, 2]}]"#;
        let d = run(&with(agents, tasks, r#"{"mode": "evaluate"}"#)).unwrap();
        assert_eq!(d.plan, Some(vec![vec![0, 0], vec![0]]));
        // Nothing else was a fleet field: the problem is today's.
        assert!(d.problem.fleet().is_none());
        // With one, the fleet carries no route or lock, so its repeats are not refused.
        let fleet = agents.replace(r#""depot": [1, 1]"#, r#""depot": [1, 1], "speed": 2"#);
        let d = run(&with(&fleet, tasks, r#"{"mode": "evaluate"}"#)).unwrap();
        assert_eq!(d.plan, Some(vec![vec![0, 0], vec![0]]));
        let f = d.problem.fleet().expect("speed is a fleet field");
        assert!(f.agents.iter().all(|a| a.route.is_none() && a.locked == 0));
        assert_eq!(f.agents[1].speed, 2.0);
        let d = decode_in(
            with(agents, tasks, r#"{"mode": "solve"}"#).as_bytes(),
            &Caps::default(),
            ModeDto::Evaluate,
        )
        .unwrap();
        assert_eq!(d.plan, Some(vec![vec![0, 0], vec![0]]));
        // Unknown ids are still refused, and so is a mode that does not exist.
        let unknown = agents.replace(r#"["0"]"#, r#"["0", "x"]"#);
        assert_eq!(
            pointers(&with(&unknown, tasks, r#"{"mode": "evaluate"}"#)),
            ["/agents/1/route/1"]
        );
        assert_eq!(
            pointers(&with(agents, tasks, r#"{"mode": "check"}"#)),
            [
                "/options/mode",
                "/agents/0/route/1",
                "/agents/0/locked",
                "/agents/1/route/0"
            ]
        );
    }

    #[test]
    fn plan_fields_round_trip_through_the_wire_form() {
        let d = run(r#"{"agents": [{"id": "a", "depot": [0, 0], "route": ["u", "t"], "locked": 1},
                                   {"id": 7, "depot": [5, 5], "available": false}],
                        "tasks": [{"id": "t", "location": [1, 1]}, {"id": "u", "location": [2, 2], "agent": "a"},
                                  {"id": 3, "location": [3, 3]}]}"#)
        .unwrap();
        let json = serde_json::to_vec(&ProblemDto::from_problem(&d.problem, None)).unwrap();
        let back = decode(&json, &Caps::default()).unwrap();
        assert_eq!(back.problem.fleet(), d.problem.fleet());
        let f = back.problem.fleet().unwrap();
        assert_eq!(
            (f.agents[0].route.clone(), f.agents[0].locked),
            (Some(vec![1, 0]), 1)
        );
        assert!(!f.agents[1].available);
        assert_eq!(f.tasks[1].agent, Some(0));
    }
}
