//! `helmsman completions SHELL`: a completion script the shell accepts and
//! that completes the commands and their flags.

use std::process::Command;

fn completions(shell: &str) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_helmsman"))
        .args(["completions", shell])
        .output()
        .expect("run helmsman")
}

/// What bash completes for the words `line` (the last one being typed).
fn bash_complete(script: &str, line: &[&str]) -> Vec<String> {
    let words: Vec<String> = line.iter().map(|w| format!("'{w}'")).collect();
    let program = format!(
        "{script}\nCOMP_WORDS=({words})\nCOMP_CWORD={cword}\nCOMP_LINE='{joined}'\nCOMP_POINT=${{#COMP_LINE}}\n\
         _helmsman helmsman '{cur}' '{prev}'\nprintf '%s\\n' \"${{COMPREPLY[@]}}\"\n",
        words = words.join(" "),
        cword = line.len() - 1,
        joined = line.join(" "),
        cur = line[line.len() - 1],
        prev = line[line.len() - 2],
    );
    let o = Command::new("bash")
        .args(["--norc", "--noprofile", "-c", &program])
        .output()
        .expect("run bash");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8_lossy(&o.stdout)
        .lines()
        .map(str::to_owned)
        .collect()
}

#[test]
fn bash_completes_the_commands_and_their_flags() {
    let o = completions("bash");
    assert!(o.status.success());
    let script = String::from_utf8(o.stdout).unwrap();
    let commands = bash_complete(&script, &["helmsman", "c"]);
    for c in ["check", "clear", "completions"] {
        assert!(commands.iter().any(|w| w == c), "{c}: {commands:?}");
    }
    assert!(!commands.iter().any(|w| w == "run"), "{commands:?}");
    let flags = bash_complete(&script, &["helmsman", "check", "s.toml", "--t"]);
    for f in ["--telemetry-hz", "--tolerance", "--timeout-ms"] {
        assert!(flags.iter().any(|w| w == f), "{f}: {flags:?}");
    }
    let flags = bash_complete(&script, &["helmsman", "monitor", "--"]);
    for f in ["--for", "--samples", "--json", "--port"] {
        assert!(flags.iter().any(|w| w == f), "monitor {f}: {flags:?}");
    }
}

#[test]
fn every_shell_clap_knows_gets_a_script_and_others_are_refused() {
    for shell in ["bash", "zsh", "fish", "elvish", "powershell"] {
        let o = completions(shell);
        assert!(o.status.success(), "{shell}");
        let text = String::from_utf8(o.stdout).unwrap();
        // Fish writes a long flag without its dashes (`-l telemetry-hz`).
        assert!(
            text.contains("preview") && text.contains("telemetry-hz"),
            "{shell}"
        );
    }
    let o = completions("tcsh");
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("possible values: bash"));
}
