# owned by the clients work; filled in as the module lands
