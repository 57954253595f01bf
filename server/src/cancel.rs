//! Cancellation of batch work (issue #17): a run started for a request stops
//! when the request is abandoned (the client disconnected, so hyper dropped
//! the handler's future) or the server shuts down. The flag travels to the
//! blocking thread as a thread-local for the duration of the closure, so the
//! engine's runs can pass [`cancelled`] to sim-core's cooperative check
//! (`sim_core::run_with_cancel`) without every batch closure threading it.

use std::cell::RefCell;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

thread_local! {
    static CURRENT: RefCell<Option<Arc<AtomicBool>>> = const { RefCell::new(None) };
}

/// Run `f` on this thread with `flag` as the current cancel flag.
pub fn scoped<T>(flag: Arc<AtomicBool>, f: impl FnOnce() -> T) -> T {
    struct Restore(Option<Arc<AtomicBool>>);
    impl Drop for Restore {
        fn drop(&mut self) {
            CURRENT.with(|c| *c.borrow_mut() = self.0.take());
        }
    }
    let _restore = Restore(CURRENT.with(|c| c.borrow_mut().replace(flag)));
    f()
}

/// Has the work running on this thread been cancelled? (`false` outside
/// [`scoped`], e.g. in the CLI.)
pub fn cancelled() -> bool {
    CURRENT.with(|c| {
        c.borrow()
            .as_ref()
            .is_some_and(|f| f.load(Ordering::Relaxed))
    })
}

/// Sets the flag when dropped: held by the request's future, so dropping
/// the future (client gone) cancels the work it started.
pub struct CancelOnDrop(pub Arc<AtomicBool>);

impl Drop for CancelOnDrop {
    fn drop(&mut self) {
        self.0.store(true, Ordering::Relaxed);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_flag_is_seen_only_inside_its_scope() {
        let flag = Arc::new(AtomicBool::new(false));
        assert!(!cancelled());
        scoped(flag.clone(), || {
            assert!(!cancelled());
            drop(CancelOnDrop(flag.clone()));
            assert!(cancelled());
        });
        assert!(!cancelled(), "restored after the scope");
    }
}
