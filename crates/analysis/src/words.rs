//! Counts in words, shared by the verdict's reasons, the report and the command line.

/// `n` things in words: `one` for a single one, else the count and `many` ("3 falls").
pub fn counted(n: usize, one: &str, many: &str) -> String {
    match n {
        1 => one.to_owned(),
        n => format!("{n} {many}"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_is_a_word_and_more_are_a_count() {
        assert_eq!(counted(1, "once", "times"), "once");
        assert_eq!(counted(0, "once", "times"), "0 times");
        assert_eq!(counted(6, "one fall", "falls"), "6 falls");
    }
}
