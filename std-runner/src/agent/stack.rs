//! Threads with room for the biggest agent: agents are built in place on the stack of the thread that runs
//! them (a 10-qubit density-matrix model holds megabytes inline).

/// Stack size for threads that build and run agents.
pub const AGENT_STACK: usize = 768 << 20;

/// Runs `f` on a thread with room for the biggest agent, returning its result.
pub fn with_agent_stack<R: Send + 'static>(f: impl FnOnce() -> R + Send + 'static) -> R {
    std::thread::Builder::new()
        .name("decohere-agent".into())
        .stack_size(AGENT_STACK)
        .spawn(f)
        .expect("spawning the agent thread")
        .join()
        .unwrap_or_else(|p| std::panic::resume_unwind(p))
}
