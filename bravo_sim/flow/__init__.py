"""The tank's own water: current fields (uniform, the RAS tank's rotational flow, a field from
a file) and the per-tick forcing that makes each link feel the flow where it is."""
