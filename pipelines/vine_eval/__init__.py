"""Closed-loop evaluation of VINE (section 3.5, Table 3.1 and Fig. 3.8)."""
