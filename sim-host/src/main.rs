//! `objsearch`: the host CLI. Thin over the library: parse, call, print.
//! Each subcommand is a module of [`cli`] with its arguments and its `run`.

use clap::{CommandFactory, FromArgMatches, Parser, Subcommand};
use objsearch_sim::cli;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "objsearch",
    about = "Object search with a Dirichlet belief and cluster goals (BBDPS paper), simulated"
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Run the paper's evaluation protocol and print its tables.
    Eval(cli::eval::EvalArgs),
    /// Train the BBDPS DQN on a world's training targets and export weights.
    Train(cli::train::TrainArgs),
    /// Re-quantise `<weights>/<world>[-geodesic5].float.json` into the `.bin`
    /// next to it (the same calibration as at the end of `train`).
    Export(cli::export::ExportArgs),
    /// Compare the float and int8 networks: Q agreement on sampled decision
    /// states, and eval SR / actions with each.
    QuantCheck(cli::quant_check::QuantCheckArgs),
    /// Run one episode and print its trace.
    Episode(cli::episode::EpisodeCmdArgs),
    /// Render a step of an episode to PNG.
    Render(cli::render::RenderArgs),
    /// Replay protocol episodes as an animated GIF or APNG (methods side by side).
    Replay(cli::replay::ReplayArgs),
    /// Write procedural floor plans (ROS map YAML + PGM, objects, PNG preview).
    Generate(cli::generate::GenerateArgs),
    /// Fit the softmax temperature on simulated validation detections.
    Calibrate(cli::calibrate::CalibrateArgs),
    /// List the weights store's files for each world and variant, and
    /// check that they load.
    Weights(cli::weights::WeightsArgs),
    /// Show the search configuration in effect (`--print`), as TOML.
    Config(cli::config::ConfigArgs),
}

fn run(cmd: Cmd) -> anyhow::Result<()> {
    match cmd {
        Cmd::Eval(a) => cli::eval::run(a),
        Cmd::Train(a) => cli::train::run(a),
        Cmd::Export(a) => cli::export::run(a),
        Cmd::QuantCheck(a) => cli::quant_check::run(a),
        Cmd::Episode(a) => cli::episode::run(a),
        Cmd::Render(a) => cli::render::run(a),
        Cmd::Replay(a) => cli::replay::run(a),
        Cmd::Calibrate(a) => cli::calibrate::run(a),
        Cmd::Generate(a) => cli::generate::run(a),
        Cmd::Weights(a) => cli::weights::run(a),
        Cmd::Config(a) => cli::config::run(a),
    }
}

/// `cmd` with every option that takes a value accepting a negative number
/// as that value (`--episodes -1` is then refused by the option's own range
/// check, naming it, not by clap as "unexpected argument '-1'"), in every
/// subcommand.
fn negative_values(cmd: clap::Command) -> clap::Command {
    cmd.mut_args(|a| {
        if a.get_action().takes_values() && !a.is_positional() {
            a.allow_negative_numbers(true)
        } else {
            a
        }
    })
    .mut_subcommands(negative_values)
}

/// The command line, parsed with [`negative_values`].
fn parse<I, T>(args: I) -> Result<Cli, clap::Error>
where
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    let matches = negative_values(Cli::command()).try_get_matches_from(args)?;
    Cli::from_arg_matches(&matches)
}

fn main() -> ExitCode {
    // Exit quietly when stdout is closed early (`objsearch eval | head`).
    std::panic::set_hook(Box::new(|info| {
        let msg = info.to_string();
        if msg.contains("Broken pipe") {
            std::process::exit(0);
        }
        eprintln!("{msg}");
    }));
    // Usage errors (an unknown method, a bad number) exit 1 like every other
    // error; help and version exit 0.
    let cli = match parse(std::env::args_os()) {
        Ok(cli) => cli,
        Err(e) => {
            let _ = e.print();
            return if e.use_stderr() {
                ExitCode::FAILURE
            } else {
                ExitCode::SUCCESS
            };
        }
    };
    // Searches at the host capacity need more stack than rayon's default:
    // the command runs on the library's pool (its stack size per worker).
    let result = match objsearch_sim::on_pool(None, || run(cli.cmd)) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("error: starting the worker threads: {e}");
            return ExitCode::FAILURE;
        }
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(args: &[&str]) -> Result<Cli, clap::Error> {
        super::parse(std::iter::once("objsearch").chain(args.iter().copied()))
    }

    #[test]
    fn spellings_parse_and_unknown_values_are_usage_errors() {
        assert!(parse(&[
            "eval",
            "--method",
            "bbdps-geodesic5-float",
            "--brain",
            "qemu"
        ])
        .is_ok());
        assert!(parse(&["train", "--variant", "geodesic5"]).is_ok());
        assert!(parse(&["episode", "--method", "pcss", "--index", "3"]).is_ok());
        for bad in [
            &["eval", "--method", "bbdps5"][..],
            &["eval", "--brain", "tpu"],
            &["quant-check", "--variant", "paper5"],
        ] {
            let e = parse(bad).err().expect("refused");
            assert!(e.use_stderr(), "{bad:?}");
            assert!(e.to_string().contains("invalid value"), "{bad:?}: {e}");
        }
        assert!(!parse(&["--help"]).err().expect("help").use_stderr());
    }

    #[test]
    fn a_negative_number_is_a_value_refused_by_its_option() {
        for (args, option) in [
            (&["eval", "--episodes", "-1"][..], "--episodes"),
            (&["episode", "--index", "-3"], "--index"),
            (&["generate", "--count", "-2"], "--count"),
        ] {
            let e = parse(args).err().expect("refused");
            let msg = e.to_string();
            assert!(
                msg.contains(option) && msg.contains("'-"),
                "{args:?}: {msg}"
            );
            assert!(!msg.contains("unexpected argument"), "{args:?}: {msg}");
        }
        // A float option takes it as its value (its range is checked later).
        assert!(parse(&["eval", "--resolution", "-0.3"]).is_ok());
    }
}
