//! Where a key is written in a cell file, for errors found after parsing
//! (`agents[2].roles`, `social.rules.helper.range`): the key's line, or that of the
//! nearest table holding it when the key itself is not written (a default).

use toml_edit::{ImDocument, Item};

/// The 1-based line of `key` (dotted, `name[i]` for the i-th of an array of
/// tables) in the TOML `text`, or of its nearest written parent.
pub fn line_of(text: &str, key: &str) -> Option<usize> {
    let doc = ImDocument::parse(text).ok()?;
    let mut item: &Item = doc.as_item();
    let mut span = None;
    for part in key.split('.') {
        let (name, index) = match part.split_once('[') {
            Some((name, rest)) => (name, rest.trim_end_matches(']').parse::<usize>().ok()),
            None => (part, None),
        };
        let Some(next) = item.get(name) else { break };
        item = next;
        span = item.span().or(span);
        if let Some(i) = index {
            let Some(next) = item.get(i) else { break };
            item = next;
            span = item.span().or(span);
        }
    }
    let start = span?.start;
    Some(text[..start.min(text.len())].matches('\n').count() + 1)
}

#[cfg(test)]
mod tests {
    use super::*;

    const TEXT: &str = "name = \"t\"\n[grid]\nwidth = 4\n\n[[agents]]\nid = 1\n\n[[agents]]\nid = 2\nroles = [\"follower\"]\n";

    #[test]
    fn a_key_is_found_on_its_line_and_a_default_on_its_tables() {
        assert_eq!(line_of(TEXT, "grid.width"), Some(3));
        assert_eq!(line_of(TEXT, "agents[1].roles"), Some(10));
        assert_eq!(line_of(TEXT, "agents[0].id"), Some(6));
        assert!(line_of(TEXT, "agents[0].roles").is_some_and(|l| (5..=6).contains(&l)));
        assert_eq!(line_of(TEXT, "grid.height"), line_of(TEXT, "grid"));
        assert_eq!(line_of(TEXT, "clock.rate_hz"), None);
    }
}
