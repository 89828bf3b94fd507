//! bridge-sim (in progress).
#[derive(Debug, Clone, clap::Args)]
pub struct BridgeSimArgs {
    #[arg(long)]
    pub listen: String,
}
pub fn bridge_sim(_a: &BridgeSimArgs) -> anyhow::Result<()> { anyhow::bail!("not yet") }
