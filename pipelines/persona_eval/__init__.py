"""MASK's evaluation without people (`make eval-persona`): scripted people played to every
persona, behaviour traces on two disjoint seed blocks, and two proxies of the user study's
identification: distinguishable (a classifier) and recognisable (judges of a plain-language
account). docs/persona.md says how to read it."""
