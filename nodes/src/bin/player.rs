//! The `player` node: parses the ROS command line and hands over to
//! [`dbw_nodes::player_node::run`].

fn main() -> std::process::ExitCode {
    dbw_nodes::runtime::main_with("player", dbw_nodes::player_node::run)
}
