# One assembled substructure, as part of AssemblyState.
uint32 index                # substructure index, 1-based
string type_name            # substructure type in the database (e.g. truss_bay13)
uint32[] neighbours         # 1-based indices of the adjacent substructures
float64 x_offset            # m, x position of the substructure root frame in the assembly
float64 attached_at         # s, simulation time at which it was attached
