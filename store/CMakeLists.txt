# owned by the store work; filled in as the module lands
