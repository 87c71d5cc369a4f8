# owned by the optim work; filled in as the module lands
