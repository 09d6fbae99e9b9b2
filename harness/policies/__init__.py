"""Policies: scripted baselines and learned-actor folders, their fixed input features, export."""
