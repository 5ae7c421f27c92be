//! Between dotted key paths and positions in the TOML text.

use toml::de::{DeTable, DeValue};
use toml::Spanned;

/// One step of a dotted path: `a.b[2].c` is `Key(a), Key(b), Index(2), Key(c)`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) enum Seg {
    Key(String),
    Index(usize),
}

/// Splits a dotted path (`init.uav[2].speed`); `None` if it is malformed (empty key, bad index).
pub(crate) fn parse_path(path: &str) -> Option<Vec<Seg>> {
    let mut segs = Vec::new();
    for part in path.split('.') {
        let (name, mut rest) = match part.find('[') {
            Some(i) => part.split_at(i),
            None => (part, ""),
        };
        let name = name.trim();
        if name.is_empty()
            || !name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
        {
            return None;
        }
        segs.push(Seg::Key(name.to_string()));
        while !rest.is_empty() {
            let close = rest.find(']')?;
            let idx: usize = rest.get(1..close)?.trim().parse().ok()?;
            segs.push(Seg::Index(idx));
            rest = &rest[close + 1..];
            if !rest.is_empty() && !rest.starts_with('[') {
                return None;
            }
        }
    }
    Some(segs)
}

/// Renders path segments back to the dotted form.
pub(crate) fn render_path(segs: &[Seg]) -> String {
    let mut s = String::new();
    for seg in segs {
        match seg {
            Seg::Key(k) => {
                if !s.is_empty() {
                    s.push('.');
                }
                s.push_str(k);
            }
            Seg::Index(i) => s.push_str(&format!("[{i}]")),
        }
    }
    if s.is_empty() {
        "<document>".to_string()
    } else {
        s
    }
}

/// 1-based line and column (in characters) of byte offset `offset` of `text`.
pub(crate) fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let mut offset = offset.min(text.len());
    while !text.is_char_boundary(offset) {
        offset -= 1;
    }
    let before = &text[..offset];
    let line = before.matches('\n').count() + 1;
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    let col = text[line_start..offset].chars().count() + 1;
    (line, col)
}

/// Dotted path of the innermost key whose key or value contains byte `offset` (the TOML must
/// parse). A table-level error (e.g. a missing key) yields the table's path. Containers are
/// searched even when their own span misses `offset`: a `[header]` table's span need not
/// cover its body.
pub(crate) fn path_at(text: &str, offset: usize) -> Option<String> {
    let doc = DeTable::parse(text).ok()?;
    let mut segs = Vec::new();
    let found = find_in_table(doc.get_ref(), offset, &mut segs)?;
    Some(render_path(&found))
}

fn hits<T>(s: &Spanned<T>, offset: usize) -> bool {
    let r = s.span();
    r.contains(&offset) || (r.is_empty() && r.start == offset)
}

fn find_in_table(t: &DeTable<'_>, offset: usize, segs: &mut Vec<Seg>) -> Option<Vec<Seg>> {
    for (k, v) in t.iter() {
        segs.push(Seg::Key(k.get_ref().to_string()));
        if hits(k, offset) {
            return Some(segs.clone());
        }
        if let Some(found) = find_in_value(v.get_ref(), offset, segs) {
            return Some(found);
        }
        if hits(v, offset) {
            return Some(segs.clone());
        }
        segs.pop();
    }
    None
}

fn find_in_value(v: &DeValue<'_>, offset: usize, segs: &mut Vec<Seg>) -> Option<Vec<Seg>> {
    match v {
        DeValue::Table(t) => find_in_table(t, offset, segs),
        DeValue::Array(a) => {
            for (i, item) in a.iter().enumerate() {
                segs.push(Seg::Index(i));
                if let Some(found) = find_in_value(item.get_ref(), offset, segs) {
                    return Some(found);
                }
                if hits(item, offset) {
                    return Some(segs.clone());
                }
                segs.pop();
            }
            None
        }
        _ => None,
    }
}

/// Dotted path of the innermost *table* containing byte `offset` (root = empty path): where a
/// "missing field" error belongs, since its span is the whole table.
pub(crate) fn table_path_at(text: &str, offset: usize) -> Option<Vec<Seg>> {
    let doc = DeTable::parse(text).ok()?;
    let mut segs = Vec::new();
    Some(table_in_table(doc.get_ref(), offset, &mut segs).unwrap_or_default())
}

fn table_in_table(t: &DeTable<'_>, offset: usize, segs: &mut Vec<Seg>) -> Option<Vec<Seg>> {
    for (k, v) in t.iter() {
        segs.push(Seg::Key(k.get_ref().to_string()));
        if let Some(found) = table_in_value(v, offset, segs) {
            return Some(found);
        }
        segs.pop();
    }
    None
}

fn table_in_value(
    v: &Spanned<DeValue<'_>>,
    offset: usize,
    segs: &mut Vec<Seg>,
) -> Option<Vec<Seg>> {
    match v.get_ref() {
        DeValue::Table(t) => {
            table_in_table(t, offset, segs).or_else(|| hits(v, offset).then(|| segs.clone()))
        }
        DeValue::Array(a) => {
            for (i, item) in a.iter().enumerate() {
                segs.push(Seg::Index(i));
                if let Some(found) = table_in_value(item, offset, segs) {
                    return Some(found);
                }
                segs.pop();
            }
            None
        }
        _ => None,
    }
}

/// Best guess of the key a *syntax* error belongs to, from the text alone (the tree cannot be
/// built): the last `[table]` / `[[array]]` header above the error line, plus the key before
/// `=` on the error line.
pub(crate) fn lexical_path_at(text: &str, offset: usize) -> String {
    let (line_no, _) = line_col(text, offset);
    let lines: Vec<&str> = text.lines().collect();
    let mut path = String::new();
    for l in lines.iter().take(line_no.saturating_sub(1)) {
        let l = l.trim();
        if l.starts_with('[') {
            if let Some(end) = l.rfind(']') {
                path = l[..end]
                    .trim_matches(|c| c == '[' || c == ']')
                    .trim()
                    .to_string();
            }
        }
    }
    if let Some(l) = lines.get(line_no.saturating_sub(1)) {
        let l = l.trim();
        if l.starts_with('[') {
            return l
                .trim_matches(|c: char| c == '[' || c == ']' || c.is_whitespace())
                .to_string();
        }
        if let Some(eq) = l.find('=') {
            let key = l[..eq].trim();
            if !key.is_empty() {
                return if path.is_empty() {
                    key.to_string()
                } else {
                    format!("{path}.{key}")
                };
            }
        }
    }
    if path.is_empty() {
        "<document>".to_string()
    } else {
        path
    }
}

/// Byte offset where the key at `path` (or the array item) starts, if it is in the text.
pub(crate) fn offset_of(text: &str, path: &str) -> Option<usize> {
    let segs = parse_path(path)?;
    let doc = DeTable::parse(text).ok()?;
    // `None` is the root table.
    let mut cur: Option<&DeValue<'_>> = None;
    let mut at = None;
    for seg in &segs {
        let item = match (seg, cur) {
            (Seg::Key(k), None) => find_key(doc.get_ref(), k)?,
            (Seg::Key(k), Some(DeValue::Table(t))) => find_key(t, k)?,
            (Seg::Index(i), Some(DeValue::Array(a))) => {
                let it = a.get(*i)?;
                (it.span().start, it.get_ref())
            }
            _ => return None,
        };
        at = Some(item.0);
        cur = Some(item.1);
    }
    at
}

fn find_key<'a, 'i>(t: &'a DeTable<'i>, k: &str) -> Option<(usize, &'a DeValue<'i>)> {
    t.iter()
        .find(|(kk, _)| kk.get_ref() == k)
        .map(|(kk, v)| (kk.span().start, v.get_ref()))
}
