//! Markdown tables for the reports: a header, an alignment row and body rows, each line written
//! as `| a | b |`.

/// How the cells of a column align.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Align {
    /// Left-aligned (`---`).
    Left,
    /// Right-aligned (`---:`), for numbers.
    Right,
}

impl Align {
    /// The column's cell in the alignment row.
    fn marker(self) -> &'static str {
        match self {
            Self::Left => "---",
            Self::Right => "---:",
        }
    }
}

/// A Markdown table, built row by row and then written out whole: the header line, the alignment
/// line, then one line per row. A cell is written as given, between `| ` and ` |`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) struct MarkdownTable {
    titles: Vec<String>,
    alignments: Vec<Align>,
    rows: Vec<Vec<String>>,
}

impl MarkdownTable {
    /// A table of the `columns` (title and alignment, in order) and no rows yet.
    pub(crate) fn header<S: Into<String>>(columns: impl IntoIterator<Item = (S, Align)>) -> Self {
        let (titles, alignments) = columns
            .into_iter()
            .map(|(title, align)| (title.into(), align))
            .unzip();
        Self {
            titles,
            alignments,
            rows: Vec::new(),
        }
    }

    /// Appends a row of `cells`, one per column.
    pub(crate) fn row<S: Into<String>>(&mut self, cells: impl IntoIterator<Item = S>) {
        self.rows.push(cells.into_iter().map(Into::into).collect());
    }

    /// Appends the table to `text`, each line ending with a newline.
    pub(crate) fn write_to(&self, text: &mut String) {
        write_line(text, &self.titles);
        text.push('|');
        for align in &self.alignments {
            text.push_str(align.marker());
            text.push('|');
        }
        text.push('\n');
        for row in &self.rows {
            write_line(text, row);
        }
    }
}

/// Appends `| a | b |` and a newline to `text`.
fn write_line(text: &mut String, cells: &[String]) {
    text.push('|');
    for cell in cells {
        text.push(' ');
        text.push_str(cell);
        text.push_str(" |");
    }
    text.push('\n');
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_table_is_its_header_alignment_and_rows() {
        let mut table = MarkdownTable::header([("planner", Align::Left), ("rmse", Align::Right)]);
        table.row(["info", "0.5"]);
        table.row(["pareto".to_owned(), String::new()]);
        let mut text = String::from("intro\n");
        table.write_to(&mut text);
        assert_eq!(
            text,
            "intro\n| planner | rmse |\n|---|---:|\n| info | 0.5 |\n| pareto |  |\n"
        );
    }

    #[test]
    fn a_table_without_rows_is_its_header() {
        let mut text = String::new();
        MarkdownTable::header([("seed", Align::Right)]).write_to(&mut text);
        assert_eq!(text, "| seed |\n|---:|\n");
    }
}
