"""The coupled wear-dynamics loop (paper Fig. 6): wear fed back into stiffness and contact
stage by stage, its figures and the reproduction study of the paper."""
