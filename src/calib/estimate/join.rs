//! How the fit's independent halves run: side by side on threads the caller starts, or in turn.

/// How the fit runs its independent halves (each triad's RLS on one side, the rest and LS with
/// FT on the other). calib starts no thread: a caller with a core to spare passes a `Join` that does.
pub trait Join {
    /// Run `side` and `main` and return both results; `side` may run on another thread
    /// while `main` runs on this one.
    fn join<A: Send, B>(&self, side: impl FnOnce() -> A + Send, main: impl FnOnce() -> B)
        -> (A, B);

    /// Whether the halves really run side by side: a pass worth splitting in two for that is
    /// otherwise done whole (one pass over the samples for both RLS filters is quicker than
    /// two in turn).
    fn side_by_side(&self) -> bool;
}

/// The halves one after the other, on the caller's thread.
#[derive(Clone, Copy, Debug, Default)]
pub struct InTurn;

impl Join for InTurn {
    fn join<A: Send, B>(
        &self,
        side: impl FnOnce() -> A + Send,
        main: impl FnOnce() -> B,
    ) -> (A, B) {
        let a = side();
        (a, main())
    }

    fn side_by_side(&self) -> bool {
        false
    }
}
