"""Layer 7, analysis and outputs: the files and figures of a run (:mod:`.files`, :mod:`.plots`), the
equivalence checks of ``validate`` (:mod:`.validation`) with the Pinocchio reference
(:mod:`.reference_pinocchio`), the Ipopt trajectory optimisation and its comparison with the
null-space method (:mod:`.trajopt`, :mod:`.compare`), and the README's studies (:mod:`.studies`)."""
