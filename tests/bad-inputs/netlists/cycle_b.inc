* included by cycle_a.cir, includes it back
.include "cycle_a.cir"
