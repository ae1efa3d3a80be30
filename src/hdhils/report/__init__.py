"""Reports: criteria tables with clause references, figures, manifests."""
