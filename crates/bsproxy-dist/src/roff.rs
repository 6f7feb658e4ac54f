//! Just enough roff for the hand-written sections of the pages: headings, tagged paragraphs,
//! plain paragraphs and literal blocks, with text escaped so a `-`, a `\` or a `…` stays itself.

/// A page being written, section by section.
#[derive(Debug, Default)]
pub struct Page {
    text: String,
}

/// `text` as roff prints it literally.
pub fn escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for (i, c) in text.chars().enumerate() {
        match c {
            '\\' => out.push_str("\\e"),
            '-' => out.push_str("\\-"),
            // A line starting with . or ' would be a request.
            '.' | '\'' if i == 0 => {
                out.push_str("\\&");
                out.push(c);
            }
            // groff reads ASCII unless preconv runs first: name the character instead.
            c if !c.is_ascii() => out.push_str(&format!("\\[u{:04X}]", u32::from(c))),
            _ => out.push(c),
        }
    }
    out
}

impl Page {
    /// The title line: `NAME(SECTION)`, dated by the version.
    pub fn title(name: &str, section: &str, version: &str) -> Page {
        let mut page = Page::default();
        page.text += &format!(
            ".TH {} {section} \"\" \"{}\" \"bsproxy\"\n",
            escape(&name.to_uppercase()),
            escape(version)
        );
        page
    }

    /// A section heading.
    pub fn section(&mut self, heading: &str) -> &mut Page {
        self.text += &format!(".SH {}\n", escape(heading));
        self
    }

    /// A paragraph.
    pub fn para(&mut self, text: &str) -> &mut Page {
        self.text += &format!(".PP\n{}\n", escape(text));
        self
    }

    /// A tagged paragraph: `tag` in bold, then `text` indented.
    pub fn item(&mut self, tag: &str, text: &str) -> &mut Page {
        self.text += &format!(".TP\n\\fB{}\\fR\n{}\n", escape(tag), escape(text));
        self
    }

    /// Lines shown as they are (an example, a file).
    pub fn literal(&mut self, lines: &str) -> &mut Page {
        self.text += ".PP\n.nf\n.RS 4\n";
        for line in lines.lines() {
            self.text += &escape(line);
            self.text.push('\n');
        }
        self.text += ".RE\n.fi\n";
        self
    }

    /// Roff already written (clap_mangen's sections).
    pub fn raw(&mut self, roff: &[u8]) -> &mut Page {
        self.text += &String::from_utf8_lossy(roff);
        self
    }

    /// The page.
    pub fn finish(&self) -> &str {
        &self.text
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_is_escaped() {
        assert_eq!(escape("--config a\\b"), "\\-\\-config a\\eb");
        assert_eq!(escape(".hidden"), "\\&.hidden");
        assert_eq!(escape("a…"), "a\\[u2026]");
    }
}
