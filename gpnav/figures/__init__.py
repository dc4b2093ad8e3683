"""Drawing functions the run writers need (matplotlib, Agg): a map frame's panels, a plan over
its map and a mosaic's panels, each drawing into a given ``ax`` or writing one PNG."""
