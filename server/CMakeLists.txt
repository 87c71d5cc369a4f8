# owned by the server work; filled in as the module lands
