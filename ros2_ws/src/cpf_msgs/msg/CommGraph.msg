# The undirected communication graph in force. Published transient_local.
std_msgs/Header header
uint32 revision                            # increments on every accepted swap
string name                                # preset name or file it came from
uint32[] ids                               # vertex ids, 1..N
uint32[] edges_from                        # edge k joins edges_from[k] and edges_to[k] (undirected)
uint32[] edges_to
float64 algebraic_connectivity             # lambda_2 of the Laplacian
