//! How a running study tells its caller what it is doing: a trait with no-op defaults, so that the
//! `drape` binary can draw an indicatif bar, a notebook a widget, and a test nothing at all, without the
//! library depending on any of them.

/// Receives a study's progress. Every method has a no-op default; `()` implements it and reports
/// nothing. A convergence study with `jobs > 1` calls it from several threads at once, hence `Sync`.
pub trait Progress: Sync {
    /// The study is about to run `total` units (points of a convergence study, cells of a stability
    /// map; a stability study's bisections add cells beyond the count).
    fn start(&self, total: u64) {
        let _ = total;
    }
    /// What is running now (a point's or a cell's name).
    fn message(&self, message: &str) {
        let _ = message;
    }
    /// One more unit is done.
    fn advance(&self) {}
    /// Something the user should know that does not stop the study (a probe point that is not a vertex).
    fn warn(&self, message: &str) {
        let _ = message;
    }
    /// The study has finished running (successfully or not).
    fn finish(&self) {}
    /// Whether the caller wants the study stopped (Ctrl-C in a notebook). Asked before every point of a
    /// convergence study and before each repeat of a point's timing runs, and before every cell and
    /// every bisection of a stability study; once it answers `true` the study starts nothing new and
    /// returns [`crate::StudyError::Failed`] ("... was cancelled ..."). A run or cell already running is
    /// finished first (a bisection runs to its end). The default never cancels.
    fn cancelled(&self) -> bool {
        false
    }
}

/// Reports nothing.
impl Progress for () {}
