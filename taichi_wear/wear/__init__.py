"""Contact and wear laws: Hertz line contact, improved Archard wear of every flank point
(paper Sec. 2.3, Eqs. 17-22) and the per-step contact integrals the dynamics kernel calls."""
