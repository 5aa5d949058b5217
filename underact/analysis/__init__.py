"""Analysis of a solved equilibrium: stability and the map's node judge, sensitivity, design rules
(docs/derivations.md)."""
