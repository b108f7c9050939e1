"""The mission node /cpf/mission and the graph-swap client (scripts/set_graph.sh)."""
