"""Interface contract, bring-up, recorder and bag tools of the ETV node suite."""
