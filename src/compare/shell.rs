//! Shell lines for the commands a sweep writes out (`commands.txt`, the
//! table's `Command:` line), quoted by `shlex` for any POSIX shell.

use std::borrow::Cow;

/// `s` as one shell word: as it is when it needs no quoting. A NUL cannot
/// stand in a shell word (nor in a path or an argument), so it is dropped.
pub fn word(s: &str) -> String {
    let s = if s.contains('\0') {
        Cow::Owned(s.replace('\0', ""))
    } else {
        Cow::Borrowed(s)
    };
    shlex::try_quote(&s)
        .map(Cow::into_owned)
        .expect("no NUL left to refuse")
}

/// The arguments as one shell line.
pub fn line(args: &[String]) -> String {
    args.iter().map(|a| word(a)).collect::<Vec<_>>().join(" ")
}
