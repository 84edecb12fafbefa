//! Reading a scene: the TOML text of the file, the `--set` overrides applied on top, and, for
//! errors, where each key and value came from (`file:line:column` or the override).

use std::path::{Path, PathBuf};

use super::validate::Issue;
use super::{Location, Scene, SceneError};

impl Scene {
    /// Reads the scene file at `path`, applies `overrides` (`key.path=value`, in order) and
    /// validates the result.
    ///
    /// # Errors
    ///
    /// [`SceneError::Read`] if the file cannot be read, otherwise as [`Scene::parse`].
    pub fn load(path: &Path, overrides: &[String]) -> Result<Scene, SceneError> {
        let text =
            read_capped(path, MAX_SCENE_BYTES).map_err(|error| SceneError::Read { path: path.to_path_buf(), error })?;
        let mut scene = Self::parse(&text, &path.display().to_string(), overrides)?;
        // Paths in a scene file are relative to the file's folder.
        if let (Some(map), Some(folder)) = (&scene.clouds.weather_map, path.parent())
            && map.is_relative()
        {
            scene.clouds.weather_map = Some(folder.join(map));
        }
        Ok(scene)
    }

    /// Parses scene `text`, applies `overrides` (`key.path=value`, in order) and validates the
    /// result. `origin` names the text in error messages (usually its file name).
    ///
    /// # Errors
    ///
    /// The first problem found, in this order: TOML syntax, a malformed override, an unknown
    /// key, a value of the wrong type or an unknown choice, a value out of range.
    pub fn parse(text: &str, origin: &str, overrides: &[String]) -> Result<Scene, SceneError> {
        let source = Source::parse(text, origin)?;
        // The same text again, as plain data to apply the overrides to. It parsed above, so an
        // error here cannot happen, but is reported the same way.
        let mut table: toml::Table =
            text.parse().map_err(|e: toml::de::Error| syntax_error(origin, text, e.span(), e.message()))?;
        let applied = overrides.iter().map(|text| Override::apply(&mut table, text)).collect::<Result<Vec<_>, _>>()?;
        let context = Context { source, overrides: applied, merged: toml::Value::Table(table) };

        let scene: Scene =
            serde_path_to_error::deserialize(context.merged.clone()).map_err(|e| context.deserialize_error(&e))?;
        scene.validate().map_err(|issue| context.range_error(issue))?;
        Ok(scene)
    }

    /// The scene as a TOML document that [`Scene::parse`] reads back to an equal scene.
    #[must_use]
    pub fn to_toml_string(&self) -> String {
        toml::to_string(self).expect("every Scene field has a TOML representation")
    }
}

/// One step of a key path: a table key or an array index.
#[derive(Debug, Clone, PartialEq)]
enum Part {
    /// A key of a table (or the name of an enum variant written as a table).
    Key(String),
    /// A position in an array, from 0.
    Index(usize),
}

/// Writes a key path the way users write it: `camera.size[1]`.
fn dotted(path: &[Part]) -> String {
    let mut text = String::new();
    for part in path {
        match part {
            Part::Key(key) if text.is_empty() => text.push_str(key),
            Part::Key(key) => {
                text.push('.');
                text.push_str(key);
            }
            Part::Index(index) => {
                text.push('[');
                text.push_str(&index.to_string());
                text.push(']');
            }
        }
    }
    text
}

/// Steps into a TOML value.
fn child<'v>(value: &'v toml::Value, part: &Part) -> Option<&'v toml::Value> {
    match part {
        Part::Key(key) => value.get(key.as_str()),
        Part::Index(index) => value.get(*index),
    }
}

/// Whether the keys of an override path are a prefix of `path`, over their common length.
fn keys_match(keys: &[&str], path: &[Part]) -> bool {
    keys.iter().zip(path).all(|(key, part)| matches!(part, Part::Key(k) if k == key))
}

/// The names between backquotes in a serde message, in order
/// (``unknown field `fovv`, expected `a` or `b` `` gives `fovv`, `a`, `b`).
fn backquoted(message: &str) -> Vec<String> {
    message.split('`').skip(1).step_by(2).map(str::to_owned).collect()
}

/// What type a schema value stands for, in words. Every integer of the format is a `u32`.
fn describe(value: &toml::Value) -> String {
    fn plural(value: &toml::Value) -> &'static str {
        match value {
            toml::Value::Float(_) => "numbers",
            toml::Value::Integer(_) => "integers",
            _ => "values",
        }
    }
    match value {
        toml::Value::Float(_) => "a number".to_owned(),
        toml::Value::Integer(_) => "an integer from 0 to 4294967295".to_owned(),
        toml::Value::Array(items) => {
            format!("an array of {} {}", items.len(), items.first().map_or("values", plural))
        }
        other => format!("a {}", other.type_str()),
    }
}

/// A TOML syntax error at the start of `span` (or of the text).
fn syntax_error(origin: &str, text: &str, span: Option<std::ops::Range<usize>>, message: &str) -> SceneError {
    let offset = span.map_or(0, |span| span.start);
    SceneError::Syntax { at: position(origin, text, offset), message: message.to_owned() }
}

/// The location of a byte offset of `text`: 1-based line and column (in characters).
fn position(origin: &str, text: &str, offset: usize) -> Location {
    let (mut line, mut column) = (1, 1);
    for (_, c) in text.char_indices().take_while(|&(i, _)| i < offset) {
        if c == '\n' {
            (line, column) = (line + 1, 1);
        } else {
            column += 1;
        }
    }
    Location::File { origin: origin.to_owned(), line, column }
}

/// A scene file's text, kept to turn key paths and byte spans into `file:line:column`.
struct Source<'a> {
    /// Name of the file, for messages.
    origin: &'a str,
    /// The text, to count lines and columns in.
    text: &'a str,
    /// The parsed text, which keeps the span of every key and value.
    document: toml_edit::Document<&'a str>,
}

impl<'a> Source<'a> {
    fn parse(text: &'a str, origin: &'a str) -> Result<Self, SceneError> {
        let document =
            toml_edit::Document::parse(text).map_err(|e| syntax_error(origin, text, e.span(), e.message()))?;
        Ok(Self { origin, text, document })
    }

    fn position(&self, offset: usize) -> Location {
        position(self.origin, self.text, offset)
    }

    /// Follows `path` as far as the file has it. Returns whether all of it was found, and the
    /// byte span of the deepest part found: its key if `want_key` and the whole path was found,
    /// otherwise its value (for a table, its `[header]`).
    fn find(&self, path: &[Part], want_key: bool) -> (bool, Option<std::ops::Range<usize>>) {
        let mut item = self.document.as_item();
        let mut span = None;
        for (depth, part) in path.iter().enumerate() {
            let (key_span, next) = match part {
                Part::Key(key) => match item.as_table_like().and_then(|t| t.get_key_value(key)) {
                    Some((key, next)) => (key.span(), next),
                    None => return (false, span),
                },
                Part::Index(index) => match item.get(*index) {
                    Some(next) => (None, next),
                    None => return (false, span),
                },
            };
            let last = depth + 1 == path.len();
            span = if last && want_key { key_span } else { next.span().or(key_span) };
            item = next;
        }
        (true, span)
    }
}

/// One `--set key.path=value` override, as applied.
struct Override<'a> {
    /// The override as given, for messages.
    text: &'a str,
    /// The key path it sets.
    keys: Vec<&'a str>,
}

impl<'a> Override<'a> {
    /// Parses `text` and sets its value in `table`, creating tables along the key path as needed.
    fn apply(table: &mut toml::Table, text: &'a str) -> Result<Self, SceneError> {
        let malformed = |reason: String| SceneError::MalformedOverride { text: shorten(text), reason };
        let Some((path, value_text)) = text.split_once('=') else {
            return Err(malformed("expected key.path=value, e.g. camera.fov_y_deg=45".to_owned()));
        };
        let keys: Vec<&str> = path.split('.').map(str::trim).collect();
        if !keys.iter().all(|key| is_bare(key)) {
            return Err(malformed(format!(
                "`{}` is not a key path of dotted bare keys, e.g. camera.fov_y_deg",
                shorten(path.trim())
            )));
        }
        let value_text = value_text.trim();
        if value_text.is_empty() {
            return Err(malformed(format!("no value after `=` for `{}`", shorten(path.trim()))));
        }
        let value = match value_text.parse::<toml::Value>() {
            Ok(value) => value,
            Err(_) if is_bare(value_text) => toml::Value::String(value_text.to_owned()),
            Err(e) => {
                return Err(malformed(format!("`{}` is not a TOML value: {}", shorten(value_text), e.message())));
            }
        };
        let (last, parents) = keys.split_last().expect("split always yields one piece");
        let mut current = table;
        for (depth, key) in parents.iter().enumerate() {
            let entry = current.entry(*key).or_insert_with(|| toml::Value::Table(toml::Table::new()));
            current = match entry {
                toml::Value::Table(inner) => inner,
                other => {
                    return Err(malformed(format!(
                        "`{}` holds a value ({}), not a table",
                        keys[..=depth].join("."),
                        other.type_str()
                    )));
                }
            };
        }
        current.insert((*last).to_owned(), value);
        Ok(Self { text, keys })
    }
}

/// Largest scene file read, bytes: far above any real scene (a few kilobytes), so a path to a
/// device or a huge file is refused instead of read without end.
pub const MAX_SCENE_BYTES: u64 = 1 << 20;

/// The UTF-8 text of the file at `path`, refused (`InvalidData`) beyond `cap` bytes.
pub fn read_capped(path: &Path, cap: u64) -> std::io::Result<String> {
    use std::io::Read;
    let mut text = String::new();
    std::fs::File::open(path)?.take(cap + 1).read_to_string(&mut text)?;
    if text.len() as u64 > cap {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("larger than {cap} bytes, more than a scene file holds"),
        ));
    }
    Ok(text)
}

/// Most characters of a value or an override that an error message repeats.
const MAX_ECHOED_CHARS: usize = 120;

/// `text`, cut to [`MAX_ECHOED_CHARS`] characters with a note of how long it was, so an error
/// about a huge value stays one readable line.
fn shorten(text: &str) -> String {
    let chars = text.chars().count();
    if chars <= MAX_ECHOED_CHARS {
        return text.to_owned();
    }
    let head: String = text.chars().take(MAX_ECHOED_CHARS).collect();
    format!("{head}… ({chars} characters)")
}

/// Whether `text` is a TOML bare key: non-empty ASCII letters, digits, `_` and `-`.
fn is_bare(text: &str) -> bool {
    !text.is_empty() && text.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
}

/// The file, the overrides applied on top, and the merged result: what errors are located in.
struct Context<'a> {
    /// The scene file.
    source: Source<'a>,
    /// The overrides, in the order they were applied.
    overrides: Vec<Override<'a>>,
    /// The file's table with the overrides applied, as deserialized.
    merged: toml::Value,
}

impl Context<'_> {
    /// Where the value (or with `want_key`, the key) at `path` came from: the last override that
    /// set it or a table above it, else its place in the file, else an override that created it
    /// (an unknown table), else the nearest table above it in the file (for a default value).
    fn locate(&self, path: &[Part], want_key: bool) -> Location {
        let overrides = || self.overrides.iter().rev();
        if let Some(set) = overrides().find(|o| o.keys.len() <= path.len() && keys_match(&o.keys, path)) {
            return Location::Override(shorten(set.text));
        }
        let (found, span) = self.source.find(path, want_key);
        if !found && let Some(set) = overrides().find(|o| o.keys.len() > path.len() && keys_match(&o.keys, path)) {
            return Location::Override(shorten(set.text));
        }
        self.source.position(span.map_or(0, |span| span.start))
    }

    /// The merged value at `path` in TOML syntax, if it is there.
    fn written(&self, path: &[Part]) -> Option<String> {
        path.iter().try_fold(&self.merged, child).map(|value| shorten(&value.to_string()))
    }

    fn deserialize_error(&self, error: &serde_path_to_error::Error<toml::de::Error>) -> SceneError {
        let path: Vec<Part> = error
            .path()
            .iter()
            .map_while(|segment| match segment {
                serde_path_to_error::Segment::Seq { index } => Some(Part::Index(*index)),
                serde_path_to_error::Segment::Map { key } => Some(Part::Key(key.clone())),
                serde_path_to_error::Segment::Enum { variant } => Some(Part::Key(variant.clone())),
                serde_path_to_error::Segment::Unknown => None,
            })
            .collect();
        let message = error.inner().message();
        // serde names the bad key or variant first, then the allowed ones, all in backquotes.
        let allowed: Vec<String> = backquoted(message).into_iter().skip(1).collect();
        if message.starts_with("unknown field")
            && let Some((Part::Key(key), parent)) = path.split_last()
        {
            let table = match parent {
                [] => "the top level".to_owned(),
                parent => format!("[{}]", dotted(parent)),
            };
            return SceneError::UnknownKey { at: self.locate(&path, true), key: shorten(key), table, allowed };
        }
        if message.starts_with("unknown variant") {
            return SceneError::BadChoice {
                at: self.locate(&path, false),
                path: dotted(&path),
                value: self.written(&path).unwrap_or_default(),
                choices: allowed,
            };
        }
        // Any other error is a value of the wrong shape. Describe what the format expects there:
        // follow the path in a scene that has every key, as deep as the format goes.
        let mut example = Scene::default();
        example.camera.look_at_m = Some([0.0; 3]);
        example.clouds.weather_map = Some(PathBuf::from("weather.png"));
        let schema = toml::Value::try_from(example).expect("a Scene converts to a TOML value");
        let mut expected = &schema;
        let mut depth = 0;
        while let Some(next) = path.get(depth).and_then(|part| child(expected, part)) {
            expected = next;
            depth += 1;
        }
        let path = &path[..depth];
        SceneError::WrongType {
            at: self.locate(path, false),
            path: dotted(path),
            value: self.written(path).unwrap_or_default(),
            expected: describe(expected),
        }
    }

    fn range_error(&self, issue: Issue) -> SceneError {
        let parts = |path: &str| -> Vec<Part> { path.split('.').map(|key| Part::Key(key.to_owned())).collect() };
        let path = parts(issue.path);
        let (at, value) = match (self.written(&path), issue.limited_by) {
            (Some(value), _) => (self.locate(&path, false), value),
            (None, Some(limit)) => (self.locate(&parts(limit), false), issue.value + " (default)"),
            (None, None) => (self.locate(&path, false), issue.value + " (default)"),
        };
        SceneError::OutOfRange { at, path: issue.path.to_owned(), value, allowed: issue.allowed }
    }
}
