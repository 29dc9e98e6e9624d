"""The MDTSP relaxation: collision-free lower bounds and the scenario enumerator."""
