"""Static HTML reports of result folders (`covlm report`): tables, figures, episodes and videos."""
