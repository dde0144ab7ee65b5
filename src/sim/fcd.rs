//! A streaming reader of SUMO's floating car data (`--fcd-output`): one `<timestep>` at a
//! time, in constant memory.
//!
//! FCD is machine-written XML of two elements,
//! `<timestep time="..."> <vehicle id=".." x=".." y=".." speed=".." lane=".." type=".."
//! acceleration=".."/> ... </timestep>`, so a small tag scanner is enough: it skips the
//! declaration, comments (SUMO writes its configuration into one) and any other element,
//! and unescapes the five XML entities and character references in attribute values.

use std::io::BufRead;

use crate::error::{Error, Location, Result};

/// One vehicle's state; SI units, SUMO's network coordinates (front bumper centre).
#[derive(Debug, Clone, PartialEq)]
pub struct State {
    /// SUMO vehicle id.
    pub id: String,
    /// Network x, metres.
    pub x: f64,
    /// Network y, metres.
    pub y: f64,
    /// m/s.
    pub speed: f64,
    /// m/s^2.
    pub acceleration: f64,
    /// SUMO lane id, `edge_index`.
    pub lane: String,
    /// SUMO vType id.
    pub vehicle_type: String,
}

/// All vehicles at one time.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Step {
    /// Simulated time, seconds.
    pub time: f64,
    /// The vehicles on the network then.
    pub vehicles: Vec<State>,
}

/// Reads SUMO's FCD XML output one time step at a time.
pub struct FcdReader<R> {
    input: R,
    name: String,
    line: u64,
    /// Reused buffers: the current tag, and the text before it.
    tag: Vec<u8>,
    gap: Vec<u8>,
}

impl<R: BufRead> FcdReader<R> {
    /// `name` is used in error messages.
    pub fn new(input: R, name: &str) -> Self {
        FcdReader { input, name: name.to_string(), line: 1, tag: Vec::new(), gap: Vec::new() }
    }

    fn error(&self, message: impl Into<String>, text: &[u8]) -> Error {
        Error::Parse {
            at: Location { file: self.name.clone(), line: self.line, column: None },
            message: message.into(),
            text: String::from_utf8_lossy(text).into_owned(),
        }
    }

    /// Reads up to and including `delim`, counting lines; false at the end of input.
    fn read_until(&mut self, delim: u8, buf: &mut Vec<u8>) -> Result<bool> {
        let start = buf.len();
        let n = self.input.read_until(delim, buf).map_err(|e| Error::Io { path: self.name.clone(), error: e })?;
        self.line += buf[start..].iter().filter(|&&b| b == b'\n').count() as u64;
        Ok(n > 0 && buf.last() == Some(&delim))
    }

    /// The next tag's text between `<` and `>`, or None at the end of input.
    fn next_tag(&mut self) -> Result<Option<Vec<u8>>> {
        let mut gap = std::mem::take(&mut self.gap);
        gap.clear();
        let found = self.read_until(b'<', &mut gap)?;
        if !found && !gap.iter().all(u8::is_ascii_whitespace) {
            return Err(self.error("text after the last element", &gap));
        }
        self.gap = gap;
        if !found {
            return Ok(None);
        }
        let mut tag = std::mem::take(&mut self.tag);
        tag.clear();
        loop {
            if !self.read_until(b'>', &mut tag)? {
                return Err(self.error("the file ends inside a tag (is the FCD file complete?)", &tag));
            }
            // A '>' may stand inside a quoted value or a comment: read on to the real end.
            let comment_open = tag.starts_with(b"!--") && !tag.ends_with(b"-->");
            let quote_open = !tag.starts_with(b"!--") && tag.iter().filter(|&&b| b == b'"').count() % 2 == 1;
            if !comment_open && !quote_open {
                break;
            }
        }
        tag.pop(); // the '>'
        Ok(Some(tag))
    }

    /// The next `<timestep>` with its vehicles, or None after the last one.
    pub fn next_step(&mut self) -> Result<Option<Step>> {
        let mut step: Option<Step> = None;
        while let Some(tag) = self.next_tag()? {
            let result = self.handle(&tag, &mut step);
            self.tag = tag;
            if result? {
                return Ok(step);
            }
        }
        match step {
            Some(_) => Err(self.error("the file ends inside a <timestep> (is the FCD file complete?)", b"")),
            None => Ok(None),
        }
    }

    /// Takes one tag into `step`; true when it closed a timestep.
    fn handle(&self, tag: &[u8], step: &mut Option<Step>) -> Result<bool> {
        if tag.starts_with(b"?") || tag.starts_with(b"!") {
            return Ok(false);
        }
        if tag == b"/timestep" {
            return match step {
                Some(_) => Ok(true),
                None => Err(self.error("</timestep> without <timestep>", tag)),
            };
        }
        let (name, attrs) = split_name(tag);
        match name {
            b"timestep" => {
                if step.is_some() {
                    return Err(self.error("<timestep> inside a timestep", tag));
                }
                let mut attrs = self.attributes(attrs)?;
                let time = self.number(&mut attrs, "time", tag)?;
                *step = Some(Step { time, vehicles: Vec::new() });
                // An empty step may be written as <timestep time=".."/>.
                Ok(tag.ends_with(b"/"))
            }
            b"vehicle" => {
                let Some(s) = step.as_mut() else {
                    return Err(self.error("<vehicle> outside a timestep", tag));
                };
                let mut a = self.attributes(attrs)?;
                s.vehicles.push(State {
                    id: self.text(&mut a, "id", tag)?,
                    x: self.number(&mut a, "x", tag)?,
                    y: self.number(&mut a, "y", tag)?,
                    speed: self.number(&mut a, "speed", tag)?,
                    acceleration: self.number(&mut a, "acceleration", tag)?,
                    lane: self.text(&mut a, "lane", tag)?,
                    vehicle_type: self.text(&mut a, "type", tag)?,
                });
                Ok(false)
            }
            _ => Ok(false), // fcd-export, persons, containers
        }
    }

    /// `name="value"` pairs (either quote), values unescaped.
    fn attributes<'a>(&self, mut s: &'a [u8]) -> Result<Vec<(&'a [u8], String)>> {
        let mut out = Vec::new();
        loop {
            s = s.trim_ascii_start();
            if s.is_empty() || s == b"/" {
                return Ok(out);
            }
            let eq = s.iter().position(|&b| b == b'=').ok_or_else(|| self.error("an attribute without a value", s))?;
            let name = s[..eq].trim_ascii();
            let rest = s[eq + 1..].trim_ascii_start();
            let quote = *rest.first().filter(|q| **q == b'"' || **q == b'\'').ok_or_else(|| self.error("an unquoted attribute value", s))?;
            let end = rest[1..].iter().position(|&b| b == quote).ok_or_else(|| self.error("an unterminated attribute value", s))?;
            let value = std::str::from_utf8(&rest[1..1 + end]).map_err(|_| self.error("an attribute value that is not UTF-8", name))?;
            out.push((name, unescape(value).ok_or_else(|| self.error("an unknown XML entity", value.as_bytes()))?));
            s = &rest[end + 2..];
        }
    }

    /// Takes the attribute `name` out of `attrs`.
    fn text(&self, attrs: &mut Vec<(&[u8], String)>, name: &str, tag: &[u8]) -> Result<String> {
        match attrs.iter().position(|(n, _)| *n == name.as_bytes()) {
            Some(i) => Ok(attrs.swap_remove(i).1),
            None => Err(self.error(format!("no {name} attribute{}", hint(name)), tag)),
        }
    }

    fn number(&self, attrs: &mut Vec<(&[u8], String)>, name: &str, tag: &[u8]) -> Result<f64> {
        let v = self.text(attrs, name, tag)?;
        v.trim().parse::<f64>().ok().filter(|x| x.is_finite()).ok_or_else(|| self.error(format!("{name} is not a finite number"), v.as_bytes()))
    }
}

fn hint(name: &str) -> &'static str {
    match name {
        "acceleration" => " (run sumo with --fcd-output.acceleration)",
        _ => "",
    }
}

fn split_name(tag: &[u8]) -> (&[u8], &[u8]) {
    let end = tag.iter().position(|b| b.is_ascii_whitespace() || *b == b'/').unwrap_or(tag.len());
    (&tag[..end], &tag[end..])
}

/// XML's five named entities and character references; None for any other entity.
fn unescape(s: &str) -> Option<String> {
    if !s.contains('&') {
        return Some(s.to_string());
    }
    let mut out = String::with_capacity(s.len());
    let mut rest = s;
    while let Some(i) = rest.find('&') {
        out.push_str(&rest[..i]);
        let end = rest[i..].find(';')? + i;
        let entity = &rest[i + 1..end];
        let c = match entity {
            "amp" => '&',
            "lt" => '<',
            "gt" => '>',
            "quot" => '"',
            "apos" => '\'',
            _ => {
                let code = match entity.strip_prefix("#x").or_else(|| entity.strip_prefix("#X")) {
                    Some(hex) => u32::from_str_radix(hex, 16).ok()?,
                    None => entity.strip_prefix('#')?.parse().ok()?,
                };
                char::from_u32(code)?
            }
        };
        out.push(c);
        rest = &rest[end + 1..];
    }
    out.push_str(rest);
    Some(out)
}
