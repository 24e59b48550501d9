time: &a [*a]
