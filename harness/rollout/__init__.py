"""Running episodes: the episode runner and its hooks, who flies against whom, resumable run
folders split into shards, and where shards fly (this process, local workers, Ray)."""
