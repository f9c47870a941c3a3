//! `map SESSION` of a session no walk was started in (a `record` session: no `[plan]`, no
//! receiver). Its samples are a walk only by a plan, and the command line may give one: then
//! they are mapped as the file `SESSION/samples.csv` would be with the same flags. Without it
//! the refusal says which flags make the map.

use super::map::Args;
use crate::io::session::{META_FILE, SAMPLES_FILE, SessionMeta};
use anyhow::bail;

/// Points `args.file` at the session's `samples.csv` when the session has no `[plan]` and the
/// command line gives one; refuses, saying how, when it gives none. Sessions with a plan (and
/// anything that is not a session, or whose `session.toml` cannot be read, which its reader
/// names) are left as they are.
pub(super) fn plan_from_the_command_line(args: &mut Args) -> anyhow::Result<()> {
    let dir = args.file.clone();
    if !super::session_input::is_session_dir(&dir) {
        return Ok(());
    }
    let Ok(meta) = SessionMeta::read(&dir) else {
        return Ok(());
    };
    if meta.plan.is_some() {
        return Ok(());
    }
    let samples = dir.join(SAMPLES_FILE);
    if args.strips.is_some() && args.spacing.is_some() && args.speed.is_some() {
        args.file = samples;
        return Ok(());
    }
    bail!(
        "{}: no [plan]: no walk was started in this session; give the plan walked with --strips N --spacing M --speed MPS to map its samples ({}) by it",
        dir.join(META_FILE).display(),
        samples.display()
    )
}
