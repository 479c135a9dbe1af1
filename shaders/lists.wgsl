// Reading the neighbour lists that `density` (fluid → fluid, fluid → wall) and
// `boundary_weights` (wall → fluid) build once per step from the cell walk, in the walk's order:
// a pass that iterates a list adds the same terms in the same order as one that walks the cells.
// Row 0 of a list holds the count (or LIST_OVERFLOW), rows 1.. the indices, strided by the item
// count. Include only with the lists the family binds (`list_ff`, `list_fw`, `list_wf`).
