"""The browser viewer of the transpressor toolkit: meshcat scenes of the IKS, their server."""
