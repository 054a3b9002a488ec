"""The paper's analysis: force directions (1)–(4), supporting ranges (Tables I/II), torques."""
