"""The policy: the five models of the paper's table (`models`), their network (`network`), what they read
(`observation`, `query_features`), their files (`checkpoint`) and a trained policy as an agent (`agent`)."""
