"""Independent cross-check of the rig model in exudyn: the same spec built as an exudyn system
(:mod:`.build`), its stick modes (:mod:`.modes`) and a driven run with bristle friction (:mod:`.drive`)."""
